"""A training checkpoint keeps the per-batch history of its last epoch only.

Those of earlier epochs made the file grow with every epoch (4.4 MB at epoch
189 of a pooled BCI IV-2b fit); ``save_batches=True`` keeps them all.
"""

from __future__ import annotations

import json
import warnings

import pytest
import torch
from _data import planted_trials

from skeegvid import EEGVIDClassifier
from skeegvid.callbacks import TrainingCheckpoint

FAST = dict(window_size=64, latent_dim=16, batch_size=8, verbose=0, random_state=0)


def _fit(ckpt, max_epochs=3):
    X, y = planted_trials(n_trials=12, n_windows=3, seed=0)
    clf = EEGVIDClassifier(
        "EEGNetv4", pretrain=False, max_epochs=max_epochs, lr=1e-2, callbacks=[ckpt], **FAST
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return clf.fit(X, y)


def _saved_history(ckpt):
    return json.loads(torch.load(ckpt.path, weights_only=True)["history"])


@pytest.mark.parametrize("save_batches", [False, True])
def test_the_file_keeps_the_last_epochs_batches(tmp_path, save_batches):
    ckpt = TrainingCheckpoint(tmp_path, save_batches=save_batches)
    history = json.loads(json.dumps(list(_fit(ckpt).history_)))
    saved = _saved_history(ckpt)
    assert len(saved) == len(history) == 3
    assert all(len(row["batches"]) > 1 for row in history)
    assert saved[-1] == history[-1]
    for row, full in zip(saved[:-1], history[:-1]):
        assert row["batches"] == (full["batches"] if save_batches else [])
        # the epoch-level entries, batch counts included, are all kept
        assert {k: v for k, v in row.items() if k != "batches"} == {
            k: v for k, v in full.items() if k != "batches"
        }


def test_a_resumed_fit_has_the_restored_epochs_without_batches(tmp_path):
    first = TrainingCheckpoint(tmp_path)
    _fit(first, max_epochs=2)
    state = torch.load(first.path, weights_only=True)
    state["finished"] = False  # as if interrupted after its second epoch
    torch.save(state, first.path)
    resumed = TrainingCheckpoint(tmp_path)
    history = _fit(resumed, max_epochs=4).history_
    assert resumed.resumed_from_ == 2 and len(history) == 4
    assert [len(row["batches"]) > 0 for row in history] == [False, True, True, True]
    assert history[0]["train_batch_count"] > 0
