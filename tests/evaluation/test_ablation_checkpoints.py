"""benchmarks/eegvid_ablation_2b.py: each stage of a row checkpoints, so a cut-off row resumes."""

import json
from pathlib import Path

import pytest

from .conftest import load_benchmark


@pytest.fixture(scope="module")
def ablation():
    return load_benchmark("eegvid_ablation_2b")


def _checkpoints(callbacks):
    from skeegvid.callbacks import TrainingCheckpoint

    return [Path(cb.dirname) for cb in callbacks or [] if isinstance(cb, TrainingCheckpoint)]


def test_both_stages_checkpoint_after_the_option_callbacks(ablation, tmp_path):
    from skeegvid.callbacks import CriterionOptions

    pipe = ablation.build("smooth", "yes", 0, "quick", 2, checkpoint_dir=tmp_path)
    clf = pipe[-1]
    assert _checkpoints(clf.callbacks) == [tmp_path / "stage2"]
    assert _checkpoints(clf.pretrain.callbacks) == [tmp_path / "stage1"]
    # the option set's own callback stays, first
    assert isinstance(clf.callbacks[0], CriterionOptions)
    assert isinstance(clf.pretrain.callbacks[0], CriterionOptions)


def test_without_a_folder_nothing_is_saved(ablation):
    pipe = ablation.build("paper", "yes", 0, "quick", 2)
    assert _checkpoints(pipe[-1].callbacks) == []
    assert _checkpoints(pipe[-1].pretrain.callbacks) == []


def test_each_row_has_its_own_folder(ablation, tmp_path):
    keys = [json.dumps([n, a, s, "cpu", "all", None]) for n in ("paper", "smooth")
            for a in ("yes", "no") for s in (0, 1)]  # fmt: skip
    folders = {ablation.checkpoint_folder(tmp_path, "abl", k) for k in keys}
    assert len(folders) == len(keys)
    assert all(f.parent == tmp_path / "checkpoints" / "abl" for f in folders)
    # the same row finds the same folder again (that is how a rerun resumes)
    assert ablation.checkpoint_folder(tmp_path, "abl", keys[0]) in folders
