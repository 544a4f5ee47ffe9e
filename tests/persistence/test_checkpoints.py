"""A crafted training checkpoint cannot rewrite settings (issue 39, item 13).

The checkpoint's fingerprint can be computed for public data, so its callback
section is input from outside: only known training-state fields are restored,
never paths or settings, and never on the checkpoint callback itself.
"""

from __future__ import annotations

import warnings

import pytest
import torch
from _data import planted_trials
from skorch.callbacks import EarlyStopping

from skeegvid import EEGVIDClassifier
from skeegvid.callbacks import TrainingCheckpoint, _is_state_field

FAST = dict(window_size=64, latent_dim=16, batch_size=32, verbose=0, random_state=0)


def _fit(callbacks, max_epochs):
    X, y = planted_trials(n_trials=12, n_windows=3, seed=0)
    clf = EEGVIDClassifier(
        "EEGNetv4", pretrain=False, max_epochs=max_epochs, lr=1e-2, callbacks=callbacks, **FAST
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return clf.fit(X, y)


def test_a_crafted_checkpoint_cannot_move_later_checkpoints(tmp_path):
    home, elsewhere = tmp_path / "run", tmp_path / "elsewhere"
    _fit([TrainingCheckpoint(str(home)), EarlyStopping(patience=50)], max_epochs=2)
    path = home / "training_checkpoint.pt"
    state = torch.load(path, weights_only=True)
    state["finished"] = False  # so that the resumed fit trains and writes again
    callbacks = state["callbacks"]
    callbacks["TrainingCheckpoint"] = {
        "dirname": str(elsewhere),
        "f_checkpoint": "x.pt",
        "every": 1000,
        "resumed_from_": 99,
    }
    es_name = next(k for k in callbacks if k.startswith("EarlyStopping"))
    callbacks[es_name] = {
        **callbacks[es_name],
        "patience": 0,
        "monitor": "train_loss",
        "lower_is_better": False,
        "_private_": 1,
        "__class__": "x",
        "on_epoch_end_": 1,
    }
    torch.save(state, path)
    path.touch()
    before = path.stat().st_mtime_ns

    ckpt, stop = TrainingCheckpoint(str(home)), EarlyStopping(patience=50)
    _fit([ckpt, stop], max_epochs=3)
    assert ckpt.dirname == str(home) and ckpt.f_checkpoint == "training_checkpoint.pt"
    assert ckpt.every == 1 and ckpt.resumed_from_ == 2
    assert stop.patience == 50 and stop.monitor == "valid_loss" and stop.lower_is_better
    assert not hasattr(stop, "_private_") and not hasattr(stop, "on_epoch_end_")
    assert not elsewhere.exists()
    assert path.stat().st_mtime_ns != before  # the next checkpoint went where it belongs
    # the state fields themselves are restored (early stopping's counters)
    assert isinstance(stop.best_epoch_, int)


@pytest.mark.parametrize(
    ("key", "restored"),
    [
        ("misses_", True),
        ("best_epoch_", True),
        ("dirname", False),
        ("patience", False),
        ("_fingerprint_", False),
        ("__dict__", False),
        ("monitor", False),
        ("a b_", False),
    ],
)
def test_only_state_fields_are_restorable(key, restored):
    stop = EarlyStopping()
    stop.on_train_begin(net=None)  # sets its state fields
    assert _is_state_field(stop, key) is restored
