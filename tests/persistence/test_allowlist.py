"""The allow-list names real definitions, in their roles (a moved class fails here)."""

from __future__ import annotations

import pytest

from skeegvid._allowlist import CONSTRUCT, FUNCTIONS, REFERENCE, resolve, untrusted
from skeegvid.persistence import TRUSTED_TYPES

ENTRIES = [("object", n) for n in CONSTRUCT] + [("class", n) for n in REFERENCE]
ENTRIES += [("function", n) for n in FUNCTIONS]


@pytest.mark.parametrize(("role", "name"), sorted(ENTRIES))
def test_every_entry_resolves_to_its_own_definition(role, name):
    module, _, qualname = name.rpartition(".")
    obj = resolve(role, module, qualname)
    assert f"{obj.__module__}.{obj.__qualname__}" == name


def test_roles_are_exclusive_and_listed():
    assert not CONSTRUCT & REFERENCE
    assert set(TRUSTED_TYPES) == CONSTRUCT | REFERENCE | FUNCTIONS
    # a value-only class is not one the loader may build, and the reverse
    assert untrusted([("object", "torch.optim.adamw", "AdamW")]) == ["torch.optim.adamw.AdamW"]
    assert untrusted([("class", "sklearn.pipeline", "Pipeline")]) == ["sklearn.pipeline.Pipeline"]
    assert untrusted([("class", "braindecode.models.eegnet", "EEGNet")]) == []


def test_the_causal_pipeline_and_the_regularisation_callbacks_round_trip(tmp_path):
    # Each is something the estimators and make_preprocessing build: a file holding
    # one must load (they were left off the list once, and loading refused them).
    import numpy as np
    from _data import planted_trials

    from skeegvid import EEGVIDClassifier, make_pipeline, make_preprocessing
    from skeegvid.callbacks import CriterionOptions
    from skeegvid.nn.augment import AugmentBatches
    from skeegvid.persistence import load, save

    X, y = planted_trials(n_trials=16, n_windows=5, window=128, strength=2.0, seed=0)
    callbacks = [
        CriterionOptions(label_smoothing=0.1),
        AugmentBatches([("SmoothTimeMask", {"probability": 0.5})]),
    ]
    clf = EEGVIDClassifier(
        "EEGNet",
        sfreq=64.0,
        pretrain=False,
        max_epochs=1,
        verbose=0,
        random_state=0,
        callbacks=callbacks,
    )
    model = make_pipeline(make_preprocessing(128.0, causal=True), clf).fit(X, y)
    save(model, tmp_path / "m")
    np.testing.assert_array_equal(load(tmp_path / "m").predict_proba(X), model.predict_proba(X))
