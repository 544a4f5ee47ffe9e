"""Shared fixtures of the evaluation tests: a small hand-written results file."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from skeegvid.evaluation.protocols import RESULT_COLUMNS

BENCHMARKS = Path(__file__).resolve().parents[2] / "benchmarks"


def load_benchmark(name: str):
    """The script ``benchmarks/<name>.py`` as a module (benchmarks/ is not a package)."""
    spec = importlib.util.spec_from_file_location(name, BENCHMARKS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def small_grid(**overrides):
    """A driver :class:`~skeegvid.evaluation.driver.Grid`: pooled EEGNet, seed 0, one config."""
    from skeegvid.evaluation.driver import Grid

    settings = dict(
        protocol="pooled",
        budget="quick",
        models=["eegnet"],
        seeds=[0],
        lambdas=[0.1],
        predictors=["rope"],
        objectives=["full"],
        stage1_data=["train"],
        fractions=["1"],  # formatted, as run_benchmark gives them
        max_epochs=100,
        patience=10,
        device="cpu",
    )
    return Grid(**{**settings, **overrides})


def _row(protocol, model, pretrain, seed, subject, win, trial, **kw):
    row = dict.fromkeys(RESULT_COLUMNS)
    row.update(
        dataset="bciciv2b",
        protocol=protocol,
        model=model,
        pretrain=pretrain,
        seed=seed,
        subject=subject,
        n_train_trials=100,
        n_test_trials=50,
        n_train_windows=400,
        n_test_windows=200,
        window_accuracy=win,
        trial_accuracy=trial,
        fit_time=1.0,
        lambda_cls="0.1" if pretrain == "yes" else "-",
        predictor="rope" if pretrain == "yes" else "-",
        budget="quick",
    )
    row.update(kw)
    return row


@pytest.fixture
def results_csv(tmp_path):
    rows = []
    plain = {"all": [0.70, 0.71, 0.72], "1": [0.60] * 3, "2": [0.80] * 3}
    tlp = {"all": [0.72, 0.74, 0.70], "1": [0.65, 0.55, 0.62], "2": [0.81, 0.82, 0.79]}
    trial_plain, trial_tlp = [0.75] * 3, [0.80, 0.78, 0.74]
    for seed in range(3):
        for subject in ("all", "1", "2"):
            tp = trial_plain[seed] if subject == "all" else plain[subject][seed]
            tt = trial_tlp[seed] if subject == "all" else tlp[subject][seed]
            rows.append(_row("pooled", "eegnet", "no", seed, subject, plain[subject][seed], tp))
            rows.append(_row("pooled", "eegnet", "yes", seed, subject, tlp[subject][seed], tt))
        rows.append(_row("pooled", "tsrl", "n/a", seed, "all", np.nan, 0.716))
    for seed in range(2):
        for subject in ("1", "2"):
            rows.append(_row("within", "eegvid", "no", seed, subject, 0.60, 0.62))
            rows.append(_row("within", "eegvid", "yes", seed, subject, 0.66, 0.70))
    path = tmp_path / "results.csv"
    pd.DataFrame(rows).to_csv(path, index=False)
    return path
