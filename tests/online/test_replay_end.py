"""A replay decodes every trial of its recording and ends cleanly (issue 37)."""

from __future__ import annotations

import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from .conftest import SFREQ, lsl_or_skip

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("player_process", [False, True])
def test_a_replay_decides_its_first_and_last_trials(eegnet, player_process):
    lsl_or_skip()
    from skeegvid.online import replay, trials_to_raw

    pipe, X, y = eegnet
    # a short lead-in: the player must wait for the decoder before it plays the first trial
    raw = trials_to_raw(X[:3], y[:3], SFREQ, gap=0.3, lead_in=0.25)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = replay(
            pipe,
            raw,
            chunk_size=8,
            align="markers",
            trial_windows=2,
            timeout=10.0,
            player_process=player_process,
        )
    assert [d.true_label for d in res.trials] == list(y[:3]), res.stop_reason
    assert res.stop_reason.startswith("all ") and res.n_trial_markers == 3
    assert res.summary()["n_trials"] == 3


def test_the_command_line_replay_prints_no_liblsl_noise(eegnet, tmp_path):
    lsl_or_skip()
    from skeegvid.persistence import save

    pipe, X, y = eegnet
    model = save(pipe, tmp_path / "model")
    np.savez(tmp_path / "rec.npz", X=X[:3], y=y[:3], sfreq=SFREQ)
    env = os.environ | {"OMP_NUM_THREADS": "1", "PYTHONPATH": str(ROOT)}
    env.pop("LSLAPICFG", None)
    cmd = [sys.executable, "-m", "skeegvid.cli", "online", "--model", str(model)]
    cmd += ["--replay", str(tmp_path / "rec.npz"), "--trial-windows", "2", "-q"]
    proc = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stderr
    assert "INFO|" not in proc.stderr and "ERR|" not in proc.stderr, proc.stderr
    assert "trials decided: 3 of the 3" in proc.stdout, proc.stdout
    assert "stopped: all " in proc.stdout


def test_missing_mne_lsl_is_one_line_and_exit_2(monkeypatch, tmp_path, capsys):
    from skeegvid.cli import main

    np.savez(tmp_path / "rec.npz", X=np.zeros((1, 3, 128)), y=[0], sfreq=SFREQ)
    for name in [m for m in sys.modules if m == "mne_lsl" or m.startswith("mne_lsl.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "mne_lsl", None)  # import mne_lsl: ImportError
    code = main(["online", "--model", str(tmp_path / "m"), "--replay", str(tmp_path / "rec.npz")])
    err = capsys.readouterr().err
    assert code == 2
    assert err.strip().splitlines() == [
        'Online decoding needs mne-lsl: pip install "skeegvid[online]" (or pip install mne-lsl).'
    ]
