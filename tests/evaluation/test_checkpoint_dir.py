"""``checkpoint_dir``: the fits checkpoint outside the output folder, and resume from there."""

from __future__ import annotations

import pandas as pd
import pytest

from skeegvid.evaluation.driver import Interrupted
from skeegvid.evaluation.runner import run_benchmark

from ._faults import CtrlCOnce
from .conftest import small_grid
from .test_parallel_grid import _sorted
from .test_runner import _tiny_dataset

GRID = dict(models="eegnet", pretrain="no", seeds="0", max_epochs=3, patience=2, threads=1)


def test_a_cut_fit_resumes_from_a_chosen_checkpoint_folder(tmp_path):
    uncut = run_benchmark(
        _tiny_dataset(sfreq=100.0), "pooled", out=tmp_path / "uncut", verbose=False, **GRID
    )
    marker = tmp_path / "ctrl-c-once"
    marker.touch()
    scratch = tmp_path / "scratch"
    kw = dict(
        out=tmp_path / "out",
        verbose=False,
        checkpoint_dir=scratch,
        estimator_params={"callbacks": [CtrlCOnce(str(marker), epoch=2)]},
        **GRID,
    )
    with pytest.raises(Interrupted):
        run_benchmark(_tiny_dataset(sfreq=100.0), "pooled", **kw)
    assert not (tmp_path / "out" / "checkpoints").exists()
    (own,) = scratch.iterdir()  # one subfolder for this output folder
    assert own.name.startswith("out-")
    assert list(own.rglob("training_checkpoint.pt"))
    again = run_benchmark(_tiny_dataset(sfreq=100.0), "pooled", **kw)
    pd.testing.assert_frame_equal(_sorted(again), _sorted(uncut))
    assert not any(own.iterdir())  # the finished fit's checkpoint is gone


def test_two_output_folders_never_share_a_checkpoint(tmp_path):
    from skeegvid.evaluation.grid import plan_runs

    def folder(out):
        grid = small_grid(out=out, checkpoints=tmp_path / "scratch")
        (run,) = plan_runs(grid.models, "no", grid.seeds, *grid.axes, ["all"])
        return grid.checkpoint_dir(run)

    a, b = folder(tmp_path / "a" / "res"), folder(tmp_path / "b" / "res")
    assert a != b and a.parent.parent == b.parent.parent == tmp_path / "scratch"
    assert folder(tmp_path / "a" / "res") == a  # the same folder finds its fits again
