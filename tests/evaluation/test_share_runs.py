"""benchmarks/share_runs.py: runs two grids hold are copied once, not fitted twice."""

import pandas as pd
import pytest

from skeegvid.evaluation.results import _append, _done_keys, _read_results

from .conftest import load_benchmark


@pytest.fixture(scope="module")
def share_runs():
    return load_benchmark("share_runs").share_runs


def _run(**changes) -> pd.DataFrame:
    """One finished pooled run (its 'all' row and one subject's) with ``changes``."""
    base = {
        "dataset": "bciciv2b",
        "protocol": "pooled",
        "model": "eegnet",
        "pretrain": "no",
        "stage1_data": "train",
        "label_fraction": 1.0,
        "seed": 0,
        "window_accuracy": 0.7,
        "trial_accuracy": 0.75,
        "lambda_cls": "-",
        "predictor": "-",
        "objective": "-",
        "fold": "all",
        "budget": "cpu",
    }
    return pd.DataFrame([{**base, "subject": s, **changes} for s in ("all", "1")])


def test_only_the_shared_arms_are_copied_and_only_once(tmp_path, share_runs):
    source, destination = tmp_path / "a", tmp_path / "b"
    source.mkdir()
    destination.mkdir()
    tlp = {"pretrain": "yes", "lambda_cls": "0.1", "predictor": "rope", "objective": "full"}
    runs = [
        _run(),  # plain: shared
        _run(**tlp),  # TLP as the study runs it: shared
        _run(**tlp, seed=1),  # another seed of it: shared
        _run(**{**tlp, "lambda_cls": "0.3"}),  # an ablation: not shared
        _run(pretrain="matched"),  # compute-matched: shared
        _run(**tlp, stage1_data="train+test"),  # transductive: not shared
        _run(label_fraction=0.25),  # label scarcity: not shared
    ]
    _append(source / "results.csv", pd.concat(runs))
    # the destination already holds the plain run, with its own numbers
    _append(destination / "results.csv", _run(window_accuracy=0.5))

    assert share_runs(source, destination) == 3
    copied = _read_results(destination / "results.csv")
    assert len(copied) == 2 * 4
    assert sorted(copied["pretrain"].unique()) == ["matched", "no", "yes"]
    assert set(copied["stage1_data"]) == {"train"} and set(copied["label_fraction"]) == {"1"}
    # a run already there is left as it was, not doubled or overwritten
    plain = copied[copied["pretrain"] == "no"]
    assert len(plain) == 2 and set(plain["window_accuracy"]) == {0.5}

    # again: nothing new to copy, the file is unchanged
    before = (destination / "results.csv").read_bytes()
    assert share_runs(source, destination) == 0
    assert (destination / "results.csv").read_bytes() == before
    assert len(_done_keys(copied)) == 4


def test_a_missing_destination_folder_is_made(tmp_path, share_runs):
    source = tmp_path / "a"
    source.mkdir()
    _append(source / "results.csv", _run())
    assert share_runs(source, tmp_path / "new") == 1
    assert len(_read_results(tmp_path / "new" / "results.csv")) == 2


def test_a_missing_source_copies_nothing(tmp_path, share_runs):
    assert share_runs(tmp_path / "none", tmp_path / "b") == 0
    assert not (tmp_path / "b" / "results.csv").exists()


def test_a_run_written_twice_counts_once(tmp_path):
    # Two queues on one folder both planned the same run before either wrote it.
    path = tmp_path / "results.csv"
    assert _append(path, _run()) == 2
    assert _append(path, _run(window_accuracy=0.1)) == 0  # the second result is dropped
    assert _append(path, _run(seed=1)) == 2  # another run still goes in
    frame = _read_results(path)
    assert len(frame) == 4
    assert set(frame.loc[frame["seed"] == 0, "window_accuracy"]) == {0.7}


def test_a_file_that_already_holds_a_duplicate_is_read_once(tmp_path):
    # files written before the check above: the duplicate is dropped on reading
    path = tmp_path / "results.csv"
    _append(path, _run())
    columns = pd.read_csv(path, nrows=0).columns
    _run().reindex(columns=columns).to_csv(path, mode="a", header=False, index=False)
    raw = pd.read_csv(path)
    assert len(raw) == 4
    assert len(_read_results(path)) == 2
