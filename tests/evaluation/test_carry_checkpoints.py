"""benchmarks/carry_checkpoints.sh: a grid's mid-fit checkpoints travel through git."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "benchmarks" / "carry_checkpoints.sh"
OUT = "benchmarks/results/grid"

pytestmark = pytest.mark.skipif(shutil.which("git") is None, reason="needs git")


def _git(repo: Path, *args: str) -> str:
    # -c identity: nothing is read from or written to the home folder's config
    command = ["git", "-c", "user.name=t", "-c", "user.email=t@t", *args]
    return subprocess.run(command, cwd=repo, check=True, capture_output=True, text=True).stdout


def _carry(repo: Path) -> str:
    return subprocess.run(
        ["bash", str(SCRIPT), OUT], cwd=repo, check=True, capture_output=True, text=True
    ).stdout


@pytest.fixture
def repo(tmp_path):
    """A git repository with this project's .gitignore and a grid's output folder."""
    _git(tmp_path, "init", "-q")
    shutil.copy(ROOT / ".gitignore", tmp_path / ".gitignore")
    _git(tmp_path, "add", ".gitignore")
    _git(tmp_path, "commit", "-qm", "ignore rules")
    return tmp_path


def _write(path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(b"state")
    return path


def test_the_checkpoints_are_ignored_until_carried_then_their_removal_is_staged(repo):
    checkpoints = repo / OUT / "checkpoints"
    one = _write(checkpoints / "eegnet-no-s0-aaaa" / "stage2" / "training_checkpoint.pt")
    two = _write(checkpoints / "eegnet-yes-s1-bbbb" / "stage1" / "training_checkpoint.pt")
    _write(two.with_name("training_checkpoint.pt.tmp"))  # a save in progress
    _write(repo / OUT / ".skeegvid-lock")
    assert _git(repo, "status", "--porcelain") == ""  # .gitignore keeps them out

    assert "2 checkpoint file(s) staged" in _carry(repo)
    staged = set(_git(repo, "diff", "--cached", "--name-only").split())
    assert staged == {str(p.relative_to(repo)) for p in (one, two)}
    _git(repo, "commit", "-qm", "in flight")

    # the first fit finishes: the benchmark deletes its folder; the second goes on
    shutil.rmtree(one.parents[1])
    two.write_bytes(b"later state")
    assert "1 checkpoint file(s) staged" in _carry(repo)
    status = _git(repo, "status", "--porcelain").splitlines()
    assert sorted(status) == sorted([f"D  {one.relative_to(repo)}", f"M  {two.relative_to(repo)}"])


def test_nothing_to_carry_is_not_an_error(repo):
    assert "0 checkpoint file(s) staged" in _carry(repo)
    assert _git(repo, "status", "--porcelain") == ""
