"""benchmarks/eegvid_ablation_2b.py: the report names every command that ran its rows."""

import pytest

from .conftest import load_benchmark


@pytest.fixture(scope="module")
def ablation():
    return load_benchmark("eegvid_ablation_2b")


def _row(options, command=None):
    row = {
        "options": options, "arm": "yes", "seed": 0, "budget": "cpu", "subjects": "all",
        "max_epochs": None, "device": "cpu", "fit_time_s": 10.0, "valid_acc": 0.6,
        "valid_ce": 0.65, "test_window_accuracy": 0.7, "test_trial_accuracy": 0.72,
        "stage2": {"selected_epoch": 1, "n_epochs": 2, "curves": {}},
    }  # fmt: skip
    return row if command is None else {**row, "command": command}


def test_rows_of_two_runs_keep_both_commands(ablation):
    text = ablation.markdown([_row("paper", "run A"), _row("smooth", "run B")], "run B")
    assert "Commands (each ran some of the rows):" in text
    assert "- `run A`" in text and "- `run B`" in text


def test_rows_without_their_own_command_fall_back_to_the_file_command(ablation):
    text = ablation.markdown([_row("paper"), _row("smooth", "run B")], "run C")
    assert "- `run B`" in text and "- `run C`" in text


def test_one_command_is_named_once(ablation):
    text = ablation.markdown([_row("paper", "run A"), _row("smooth", "run A")], "run A")
    assert text.count("`run A`") == 1 and "Command:" in text
