"""Budget ``paper``: a compute-matched fit that would repeat its plain fit is not run twice.

The matched arm keeps the plain arm's patience there, so where the plain run
stops on its patience within the matched run's cap, both fits train the same
network from the same seed, epoch for epoch: the driver writes the plain
run's rows for the matched arm. The check that the shortcut is exact: the
same grid with the shortcut switched off fits the matched run and gets the
same rows.
"""

from __future__ import annotations

import pandas as pd
import pytest

from skeegvid.evaluation import driver
from skeegvid.evaluation.matched import equal_to_plain
from skeegvid.evaluation.runner import run_benchmark

from .conftest import small_grid
from .test_runner import _tiny_dataset

#: budget paper, with caps small enough for a test; one torch thread (bit-identical fits)
GRID = dict(models="eegnet", pretrain="all", seeds="0", budget="paper", patience=2, threads=1)
SAME = [
    "subject",
    "window_accuracy",
    "trial_accuracy",
    "stage2_epochs",
    "stage2_best_epoch",
    "early_stopped",
]


def _arm(frame: pd.DataFrame, arm: str) -> pd.DataFrame:
    rows = frame[frame["pretrain"] == arm].sort_values("subject", ignore_index=True)
    return rows[SAME]


@pytest.fixture(scope="module")
def fitted_twice(tmp_path_factory):
    """The grid with the matched fit really run (the shortcut off)."""
    out = tmp_path_factory.mktemp("forced")
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(driver, "equal_to_plain", lambda *args: False)
        return run_benchmark(
            _tiny_dataset(sfreq=100.0), "pooled", out=out, verbose=False, max_epochs=40, **GRID
        )


def test_the_matched_rows_are_the_plain_rows_and_a_real_fit_gives_them_too(
    tmp_path, fitted_twice, capsys
):
    frame = run_benchmark(
        _tiny_dataset(sfreq=100.0), "pooled", out=tmp_path, verbose=True, max_epochs=40, **GRID
    )
    plain, matched = _arm(frame, "no"), _arm(frame, "matched")
    assert plain["early_stopped"].all()  # the plain run stopped on its patience
    pd.testing.assert_frame_equal(matched, plain)
    pd.testing.assert_frame_equal(matched, _arm(fitted_twice, "matched"))  # the shortcut is exact

    first = frame[(frame["pretrain"] == "matched") & (frame["subject"] == "all")].iloc[0]
    tlp = frame[(frame["pretrain"] == "yes") & (frame["subject"] == "all")].iloc[0]
    assert first["max_epochs"] == tlp["stage1_epochs"] + tlp["stage2_epochs"]  # its own cap
    assert first["fit_time"] == plain_fit_time(frame)  # what the fit would have cost
    assert "without a second fit" in capsys.readouterr().err
    assert not (tmp_path / "checkpoints").exists() or not any((tmp_path / "checkpoints").iterdir())


def plain_fit_time(frame: pd.DataFrame) -> float:
    return frame[(frame["pretrain"] == "no") & (frame["subject"] == "all")].iloc[0]["fit_time"]


def test_a_plain_run_that_hit_its_cap_leaves_the_matched_run_to_fit(tmp_path, capsys):
    # max_epochs 3: the plain run stops on its cap, the matched one may train longer
    frame = run_benchmark(
        _tiny_dataset(sfreq=100.0), "pooled", out=tmp_path, verbose=True, max_epochs=3, **GRID
    )
    assert not _arm(frame, "no")["early_stopped"].any()
    log = capsys.readouterr().err
    assert "pretrain=matched seed=0 (6 epochs) ..." in log
    assert "without a second fit" not in log
    matched = frame[(frame["pretrain"] == "matched") & (frame["subject"] == "all")].iloc[0]
    assert matched["max_epochs"] > 3


def _plain(epochs, best, stopped=True, patience=2):
    return {
        "stage2_epochs": epochs,
        "stage2_best_epoch": best,
        "early_stopped": stopped,
        "patience": patience,
    }


@pytest.mark.parametrize(
    "budget, patience, row, equal",
    [
        ("paper", 2, _plain(8, 6), True),
        ("paper", 2, _plain(8, 6, stopped="True", patience=2.0), True),
        ("paper", 2, _plain(10, 8), True),
        # past the cap of 10: the matched fit keeps the best epoch so far at its cap
        ("paper", 2, _plain(11, 9), True),
        ("paper", 2, _plain(12, 10), True),
        ("paper", 2, _plain(40, 10, stopped=False), True),  # the plain run's own cap
        ("paper", 2, _plain(13, 11), False),  # its best came after the cap
        ("paper", 2, _plain(8, 8, stopped=False), False),  # its own cap came first
        ("paper", 2, _plain(8, 6, patience=5), False),
        ("cpu", 2, _plain(8, 6), False),
    ],
)
def test_the_rule(budget, patience, row, equal):
    grid = small_grid(budget=budget, patience=patience)
    caps = {"max_epochs": 10, "patience": patience}
    assert equal_to_plain(grid, caps, pd.DataFrame([row])) is equal


def test_a_plain_run_past_the_cap_whose_best_epoch_came_by_it_is_not_fitted_again(
    tmp_path, fitted_twice, monkeypatch, capsys
):
    # the matched cap set between the plain run's kept epoch and its last one
    plain = fitted_twice[(fitted_twice["pretrain"] == "no") & (fitted_twice["subject"] == "all")]
    epochs, best = int(plain["stage2_epochs"].iloc[0]), int(plain["stage2_best_epoch"].iloc[0])
    assert epochs > best  # it stopped on its patience (2) after its best epoch
    cap = epochs - 1
    caps = driver.Grid.caps

    def capped(self, run, tlp_epochs):
        out = caps(self, run, tlp_epochs)
        return {**out, "max_epochs": cap} if run.arm.value == "matched" else out

    monkeypatch.setattr(driver.Grid, "caps", capped)
    data = _tiny_dataset(sfreq=100.0)
    kw = dict(verbose=True, max_epochs=40, **GRID)
    copied = run_benchmark(data, "pooled", out=tmp_path / "copied", **kw)
    assert f"ran {epochs} epochs on the same patience and kept epoch {best}" in (
        capsys.readouterr().err
    )
    monkeypatch.setattr(driver, "equal_to_plain", lambda *args: False)
    fitted = run_benchmark(data, "pooled", out=tmp_path / "fitted", **kw)
    assert "without a second fit" not in capsys.readouterr().err

    # the real fit at that cap ran to it, restored the plain run's best epoch and scores
    real = _arm(fitted, "matched")
    assert (real["stage2_epochs"] == cap).all() and (real["stage2_best_epoch"] == best).all()
    assert not real["early_stopped"].any()
    pd.testing.assert_frame_equal(_arm(copied, "matched"), real)
    row = copied[(copied["pretrain"] == "matched") & (copied["subject"] == "all")].iloc[0]
    assert row["hit_max_epochs"] and row["max_epochs"] == cap
    assert row["fit_time"] == pytest.approx(plain_fit_time(copied) * cap / epochs)


def test_a_plain_run_from_an_earlier_call_counts_too(tmp_path, fitted_twice, capsys):
    data = _tiny_dataset(sfreq=100.0)
    kw = dict(out=tmp_path, max_epochs=40, **GRID)
    run_benchmark(data, "pooled", verbose=False, **{**kw, "pretrain": "no"})
    frame = run_benchmark(data, "pooled", verbose=True, **kw)  # plain is in the file now
    assert "without a second fit" in capsys.readouterr().err
    pd.testing.assert_frame_equal(_arm(frame, "matched"), _arm(fitted_twice, "matched"))
