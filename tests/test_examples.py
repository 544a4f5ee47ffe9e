"""The scripts in examples/ run end to end at their smallest size.

Each example reads ``SKEEGVID_EXAMPLE_SIZE``; ``tiny`` runs every step on a
few cues and one or two epochs (the numbers mean nothing), in 10-25 s. The
scripts run in a subprocess, as a user would run them, with one torch thread,
matplotlib's Agg backend and MNE / MOABB / matplotlib folders under
``tmp_path``; the test checks the exit code and the table lines each script
promises.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

# script -> (extra arguments, lines (substrings) the output must contain)
CASES = {
    "linear_probe.py": (
        [],
        [
            "chance: 12.5%",
            "Stage 1 stack seed   window    trial",
            "untrained        0",
            "latent only      0",
            "TLP              0",
            "TLP - untrained: window",
            "Reading: random EEGNet features",
        ],
    ),
    "tlp_vs_plain.py": (
        [],
        [
            "chance: accuracy 12.5%, cross-entropy ln 8 = 2.08",
            "model       seed   window    trial  win CE",
            "EEGNet         0",
            "TLP-EEGNet     0",
            "TLP - plain seed",
            "Reading: TLP-EEGNet has the higher window accuracy",
        ],
    ),
    "moabb_evaluation.py": (
        [],
        [
            "MOABB CrossSessionEvaluation on SimulatedVIG48Dataset",
            "score: accuracy on the held-out day; chance 12.5%",
            "TS+LR 8-30Hz",
            "window-shape+LR",
            "EEGNet",
            "TLP-EEGNet",
            "chance              12.5%",
            "Reading: above chance by",
        ],
    ),
    "plot_target_selection.py": (
        ["--out", "{tmp}/figure"],
        [
            "scenes, J=4 (trial)          25.0%",
            "scenes, J=4 (1-s window)     25.0%",
            "random cells, J=2            50.0%",
            "all 48 cells (Top-1)          2.1%",
            "Reading: with",
            "figure saved to",
        ],
    ),
}


def _env(tmp_path: Path) -> dict:
    env = dict(os.environ)
    for var in ("MNE_DATA", "MOABB_RESULTS", "MPLCONFIGDIR", "MNE_HOME", "_MNE_FAKE_HOME_DIR"):
        folder = tmp_path / var.strip("_").lower()
        folder.mkdir()
        env[var] = str(folder)
    env.update(
        OMP_NUM_THREADS="1",
        MKL_NUM_THREADS="1",
        MPLBACKEND="Agg",
        SKEEGVID_EXAMPLE_SIZE="tiny",
        PYTHONWARNINGS="ignore",
    )
    return env


@pytest.mark.parametrize("script", sorted(CASES))
def test_example_runs_at_tiny_size(script, tmp_path):
    args, expected = CASES[script]
    args = [a.format(tmp=tmp_path) for a in args]
    proc = subprocess.run(
        [sys.executable, str(EXAMPLES / script), *args],
        cwd=tmp_path,
        env=_env(tmp_path),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, f"{script} failed:\n{proc.stdout}\n{proc.stderr[-3000:]}"
    assert "size 'tiny'" in proc.stdout
    missing = [line for line in expected if line not in proc.stdout]
    assert not missing, f"{script}: missing {missing} in\n{proc.stdout}"
    if script == "plot_target_selection.py":
        assert (tmp_path / "figure" / "target_selection.png").stat().st_size > 0


def test_examples_are_covered():
    assert sorted(p.name for p in EXAMPLES.glob("*.py")) == sorted(CASES)
