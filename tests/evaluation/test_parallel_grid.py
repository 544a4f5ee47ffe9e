"""Fits in worker processes: the serial rows; a worker killed mid-grid loses no row."""

from __future__ import annotations

import pandas as pd
import pytest

from skeegvid.evaluation.execution import threads_per_worker
from skeegvid.evaluation.results import KEY
from skeegvid.evaluation.runner import run_benchmark

from ._faults import KillOnce
from .test_runner import _tiny_dataset

#: What must not depend on where a fit ran.
SAME = [
    "window_accuracy",
    "trial_accuracy",
    "stage1_epochs",
    "stage1_best_epoch",
    "stage2_epochs",
    "stage2_best_epoch",
    "max_epochs",
    "patience",
    "threads",
]
#: One torch thread per fit everywhere (the CLI's default): rows fitted with other
#: thread counts may differ in the last bits.
GRID = dict(models="tsrl,eegnet", pretrain="all", seeds="0", max_epochs=3, patience=2, threads=1)


def _sorted(frame: pd.DataFrame) -> pd.DataFrame:
    frame = frame.sort_values([*KEY, "subject"], ignore_index=True)
    return frame[[*KEY, "subject", *SAME]]


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    out = tmp_path_factory.mktemp("serial")
    frame = run_benchmark(_tiny_dataset(sfreq=100.0), "pooled", out=out, verbose=False, **GRID)
    assert len(frame) == 4 * 3  # 4 fits x (all + 2 subjects)
    return _sorted(frame)


def test_n_jobs_2_gives_the_serial_rows(tmp_path, serial):
    frame = run_benchmark(
        _tiny_dataset(sfreq=100.0), "pooled", out=tmp_path, verbose=False, n_jobs=2, **GRID
    )
    pd.testing.assert_frame_equal(_sorted(frame), serial)
    assert not (tmp_path / "checkpoints").exists() or not any((tmp_path / "checkpoints").iterdir())
    assert (frame["threads"] == 1).all() and frame["versions"].str.contains("torch=").all()


def test_workers_share_the_cores_by_default(tmp_path):
    grid = {**GRID, "models": "tsrl", "pretrain": "no", "threads": None}
    frame = run_benchmark(
        _tiny_dataset(sfreq=100.0), "pooled", out=tmp_path, verbose=False, n_jobs=2, **grid
    )
    assert (frame["threads"] == threads_per_worker(2)).all()


def test_threads_per_worker_shares_the_free_cores(monkeypatch):
    monkeypatch.setattr("os.sched_getaffinity", lambda pid: set(range(16)), raising=False)
    assert [threads_per_worker(n) for n in (1, 2, 3, 16, 32)] == [16, 8, 5, 1, 1]


@pytest.mark.slow
def test_a_worker_killed_mid_grid_loses_no_row(tmp_path, serial, capsys):
    marker = tmp_path / "kill-once"
    marker.touch()
    params = {"callbacks": [KillOnce(str(marker), epoch=2)]}
    kw = dict(out=tmp_path / "out", n_jobs=2, estimator_params=params, **GRID)
    first = run_benchmark(_tiny_dataset(sfreq=100.0), "pooled", **kw)
    assert not marker.exists()  # a worker died
    err = capsys.readouterr().err
    assert "FAILED" in err and "the next call runs them again" in err
    assert "TerminatedWorkerError" in (tmp_path / "out" / "errors.log").read_text()
    assert len(first) < len(serial)
    again = run_benchmark(_tiny_dataset(sfreq=100.0), "pooled", **kw)
    assert "resumes its checkpoint" in capsys.readouterr().err
    csv = pd.read_csv(tmp_path / "out" / "results.csv", keep_default_na=False)
    assert not csv.duplicated(subset=[*KEY, "subject"]).any()  # no row written twice
    pd.testing.assert_frame_equal(_sorted(again), serial)  # none lost, each as if never cut


@pytest.mark.slow
def test_a_dask_local_cluster_gives_the_serial_rows(tmp_path, serial):
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        local_directory=str(tmp_path / "dask"),
    ) as cluster:
        frame = run_benchmark(
            _tiny_dataset(sfreq=100.0),
            "pooled",
            out=tmp_path / "out",
            verbose=False,
            scheduler=cluster.scheduler_address,
            **GRID,
        )
    pd.testing.assert_frame_equal(_sorted(frame), serial)


def test_ctrl_c_stops_the_grid_without_writing_a_cut_fit(tmp_path, serial):
    from skeegvid.evaluation.driver import Interrupted

    from ._faults import CtrlCOnce

    marker = tmp_path / "ctrl-c-once"
    marker.touch()
    params = {"callbacks": [CtrlCOnce(str(marker), epoch=2)]}
    kw = dict(out=tmp_path / "out", verbose=False, estimator_params=params, **GRID)
    with pytest.raises(Interrupted):
        run_benchmark(_tiny_dataset(sfreq=100.0), "pooled", **kw)
    # skorch would have ended that stage early and the cut fit's row would count: none here
    csv = pd.read_csv(tmp_path / "out" / "results.csv", keep_default_na=False)
    assert set(csv["model"]) == {"tsrl"}
    assert any((tmp_path / "out" / "checkpoints").iterdir())
    again = run_benchmark(_tiny_dataset(sfreq=100.0), "pooled", **kw)
    pd.testing.assert_frame_equal(_sorted(again), serial)
