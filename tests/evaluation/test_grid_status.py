"""benchmarks/grid_status.py: the fits in flight, read from their mid-fit checkpoints."""

import json
from pathlib import Path

import pytest
import torch

from .conftest import load_benchmark


@pytest.fixture(scope="module")
def grid_status():
    return load_benchmark("grid_status")


def _checkpoint(path: Path, history: list[dict], finished: bool) -> None:
    path.parent.mkdir(parents=True)
    torch.save({"history": json.dumps(history), "finished": finished}, path)


def test_each_stage_reports_its_epochs_and_the_epoch_its_score_keeps(grid_status, tmp_path):
    fit = tmp_path / "checkpoints" / "eegnet-yes-s0-0a8a398df2"
    # Stage 1 keeps the best selection score (epoch 2), not the best loss (epoch 3)
    stage1 = [
        {"epoch": 1, "dur": 2.0, "valid_loss": 3.0, "valid_selection": 1.0},
        {"epoch": 2, "dur": 4.0, "valid_loss": 2.0, "valid_selection": 0.5},
        {"epoch": 3, "dur": 6.0, "valid_loss": 1.0, "valid_selection": 0.9},
    ]
    stage2 = [{"epoch": e, "dur": 1.0, "valid_loss": 1.0 / e} for e in (1, 2)]
    stage2.append({"epoch": 3, "valid_loss": None})  # an epoch cut mid-way: no duration
    _checkpoint(fit / "stage1" / "training_checkpoint.pt", stage1, finished=True)
    _checkpoint(fit / "stage2" / "training_checkpoint.pt", stage2, finished=False)

    table = grid_status.in_flight(tmp_path).set_index("stage")
    assert set(table["fit"]) == {"eegnet-yes-s0"}
    assert table.loc["stage1", "epochs run"] == 3 and table.loc["stage1", "best epoch"] == 2
    assert table.loc["stage2", "best epoch"] == 2 and not table.loc["stage2", "finished"]
    assert table.loc["stage1", "s/epoch (last 20)"] == 4.0
    # finished: nothing left; Stage 2's best epoch 2 of 3 leaves 2 + 100 - 3 epochs at 1 s
    assert table.loc["stage1", "epochs left (at least)"] == 0
    assert table.loc["stage2", "epochs left (at least)"] == 99
    assert table.loc["stage2", "h left (at least)"] == round(99 / 3600, 2)


def test_a_stage_cut_before_its_first_score_has_its_whole_patience_left(grid_status, tmp_path):
    path = tmp_path / "checkpoints" / "eegnet-no-s0-0a8a398df2" / "stage2"
    _checkpoint(path / "training_checkpoint.pt", [{"epoch": 1, "valid_loss": None}], False)
    row = grid_status.in_flight(tmp_path).iloc[0]
    assert row["epochs left (at least)"] == 99  # 0 + 100 - 1 epochs run


def test_no_checkpoints_no_rows(grid_status, tmp_path):
    assert grid_status.in_flight(tmp_path).empty


def test_as_run_costs_the_arms_median_fit_and_a_matched_copy_nothing(grid_status):
    import pandas as pd

    def row(pretrain, seed, fit_time, epochs):
        return {"model": "eegnet", "pretrain": pretrain, "seed": seed, "subject": "all",
                "fit_time": fit_time, "stage2_epochs": epochs}  # fmt: skip

    done = pd.DataFrame(
        [row("no", 0, 3600.0, 798), row("no", 1, 7200.0, 500), row("matched", 0, 3600.0, 798)]
    )
    assert grid_status._as_run(done, "eegnet", "no", 2) == 3.0  # 2 x 1.5 h
    assert grid_status._as_run(done, "eegnet", "matched", 2) == 0.0  # it repeated its plain run
    assert pd.isna(grid_status._as_run(done, "eegnet", "yes", 2))  # nothing measured
    fitted = done.assign(stage2_epochs=[798, 500, 1071])  # a matched run that was fitted
    assert grid_status._as_run(fitted, "eegnet", "matched", 2) == 2.0
