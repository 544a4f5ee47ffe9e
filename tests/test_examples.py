"""The gallery's examples (examples/**/plot_*.py) run end to end at their smallest size.

Each example reads ``SKEEGVID_EXAMPLE_SIZE``; ``tiny`` runs every step on a
few cues and one or two epochs (the numbers mean nothing), in 10-25 s. The
scripts run in a subprocess, as a user would run them, with one torch thread,
matplotlib's Agg backend, MNE / MOABB / matplotlib folders under ``tmp_path``
and, for the one that reads BCI IV-2b, a data folder that does not hold it
(it must say so and exit 0; ``-m realdata`` runs it on the real files). The
test checks the exit code and the lines each script promises.
"""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

# example (relative to examples/) -> lines (substrings) its output must contain
CASES = {
    "getting_started/plot_quick_start.py": [
        "trial accuracy",
        "window accuracy",
        "Stage 1 epochs: 2 Stage 2 epochs: 2",
    ],
    "pretraining/plot_linear_probe.py": [
        "chance: 12.5%",
        "Stage 1 stack seed   window    trial",
        "untrained        0",
        "latent only      0",
        "TLP              0",
        "TLP - untrained: window",
        "Reading: random EEGNet features",
    ],
    "pretraining/plot_grid_search_lambda_cls.py": [
        "param_tlppretrainer__lambda_cls",
        "best: {'tlppretrainer__lambda_cls'",
        "held-out day accuracy of the refitted best",
    ],
    "pretraining/plot_semi_supervised.py": [
        "training cues,",
        "labelled (25%)",
        "decoder         seed   window    trial",
        "plain              0",
        "TLP semi           0",
        "TLP + test EEG     0",
        "TLP semi - plain: window",
    ],
    "pretraining/plot_tlp_vs_plain_2b.py": [
        "No data folder found",
        "BCI IV-2b is not on this machine: nothing to run, stopping.",
    ],
    "evaluation/plot_moabb_evaluation.py": [
        "MOABB CrossSessionEvaluation on SimulatedVIG48Dataset",
        "score: accuracy on the held-out day; chance 12.5%",
        "TS+LR 8-30Hz",
        "window-shape+LR",
        "EEGNet",
        "TLP-EEGNet",
        "chance              12.5%",
        "Reading: above chance by",
    ],
    "getting_started/plot_braindecode_dataset.py": [
        "predictions: 20 (one per trial)",
        "same probabilities as the equivalent arrays: True",
        "TLPPretrainer.transform(ds_test): (20, 96)",
        "FakeDataset: 60 windows -> 20 trial predictions (20 trials)",
    ],
    "evaluation/plot_moabb_benchmark_2b.py": [
        "No data folder found",
        "BCI IV-2b is not on this machine: nothing to run, stopping.",
    ],
    "deployment/plot_save_load_resume.py": [
        "loaded model gives identical probabilities: True",
        "resumed from epoch 1, 3 epochs in all",
        "same validation losses as an uninterrupted fit: True",
        "same predictions as an uninterrupted fit: True",
    ],
    "deployment/plot_calibration.py": [
        "user A's, not calibrated",
        "user A's, calibrated (Stage 2)",
        "user B's calibration day only",
        "Stage 1 not re-run",
    ],
    "deployment/plot_online_decoding.py": [
        "window decision, trial 0",
        "trial decision, trial 0",
        "online (causal): window accuracy",
        "max |online - offline, same causal filter|",
    ],
    "deployment/plot_muse_online.py": [
        "No data folder found",
        "The Muse recordings are not on this machine: nothing to run, stopping.",
    ],
    "target_selection/plot_target_selection.py": [
        "scenes, J=4 (trial)          25.0%",
        "scenes, J=4 (1-s window)     25.0%",
        "random cells, J=2            50.0%",
        "all 48 cells (Top-1)          2.1%",
        "Reading: with",
    ],
}


def _env(tmp_path: Path) -> dict:
    env = dict(os.environ)
    for var in ("MNE_DATA", "MOABB_RESULTS", "MPLCONFIGDIR", "MNE_HOME", "_MNE_FAKE_HOME_DIR"):
        folder = tmp_path / var.strip("_").lower()
        folder.mkdir()
        env[var] = str(folder)
    (tmp_path / "no_data").mkdir()
    env.update(
        OMP_NUM_THREADS="1",
        MKL_NUM_THREADS="1",
        MPLBACKEND="Agg",
        SKEEGVID_EXAMPLE_SIZE="tiny",
        SKEEGVID_DATA=str(tmp_path / "no_data"),  # the 2b example must skip, not read
        TMPDIR=str(tmp_path),  # the examples' temporary folders, checked below
        PYTHONWARNINGS="ignore",
    )
    return env


def _run(script: str, env: dict, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(EXAMPLES / script)],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )


@pytest.mark.parametrize("script", sorted(CASES))
def test_example_runs_at_tiny_size(script, tmp_path):
    proc = _run(script, _env(tmp_path), tmp_path)
    assert proc.returncode == 0, f"{script} failed:\n{proc.stdout}\n{proc.stderr[-3000:]}"
    assert "size 'tiny'" in proc.stdout
    missing = [line for line in CASES[script] if line not in proc.stdout]
    assert not missing, f"{script}: missing {missing} in\n{proc.stdout}"
    assert not list(tmp_path.glob("skeegvid-*")), "an example left files behind"


@pytest.mark.realdata
def test_2b_example_on_the_real_data(tmp_path):
    env = _env(tmp_path)
    del env["SKEEGVID_DATA"]  # the default data folder, ../shared/data
    proc = _run("pretraining/plot_tlp_vs_plain_2b.py", env, tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "TLP - plain, seed 0" in proc.stdout


@pytest.mark.realdata
def test_muse_example_on_the_real_data(tmp_path):
    env = _env(tmp_path)
    env["SKEEGVID_DATA"] = os.environ.get("SKEEGVID_DATA", "")  # empty: ../shared/data
    proc = _run("deployment/plot_muse_online.py", env, tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    for line in ("decisions read back from the outlet", "online: window accuracy"):
        assert line in proc.stdout, proc.stdout
    assert not list(tmp_path.glob("skeegvid-*")), "an example left files behind"


def test_examples_are_covered():
    found = sorted(str(p.relative_to(EXAMPLES)) for p in EXAMPLES.rglob("*.py"))
    assert found == sorted(CASES)


@pytest.mark.parametrize("script", sorted(CASES))
def test_example_is_a_gallery_page(script):
    """A title in the docstring, prose cells, and a README.txt for its section."""
    path = EXAMPLES / script
    source = path.read_text()
    doc = ast.get_docstring(ast.parse(source))
    assert doc, f"{script} has no docstring"
    title, underline = doc.splitlines()[:2]
    assert title and set(underline) == {"="} and len(underline) >= len(title), script
    assert source.count("# %%") >= 2, f"{script}: not split into cells"
    assert (path.parent / "README.txt").is_file() and (EXAMPLES / "README.txt").is_file()
    assert "SPEC" not in source, f"{script} cites SPEC, which users do not have"
