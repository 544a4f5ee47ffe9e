"""Recordings without pickle (issues 37, 38): ``skeegvid simulate --save`` writes trials of any
length as one concatenated array plus lengths; replay reads .npz files with allow_pickle=False
and refuses one that needs pickle, saying how to convert a trusted copy.
"""

from __future__ import annotations

import re
import shlex
import warnings
from pathlib import Path

import numpy as np
import pytest

from skeegvid.cli import main
from skeegvid.datasets import load_trials, save_trials, simulate_vig48

from . import hostile

DOCS = Path(__file__).parents[2] / "docs" / "online.md"


def _simulate(tmp_path, trials_per_day=12):
    path = tmp_path / "sim.npz"
    args = ["simulate", "--days", "1", "--trials-per-day", str(trials_per_day), "--save"]
    assert main([*args, str(path)]) == 0
    return path


def test_simulate_save_round_trips_without_pickle(tmp_path, capsys):
    path = _simulate(tmp_path)  # crashed with 'could not broadcast' before
    assert f"Saved to {path}" in capsys.readouterr().out
    with np.load(path, allow_pickle=False) as f:
        assert all(f[k].dtype != object for k in f.files)
    got = load_trials(path)
    sim = simulate_vig48(n_days=1, n_trials_per_day=12, random_state=0)
    assert len({t.shape[1] for t in sim.X}) > 1  # the lengths do differ
    assert len(got.X) == len(sim.X) == 12
    for a, b in zip(got.X, sim.X):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(got.y, sim.y)
    np.testing.assert_array_equal(got.extra["day"], sim.day)
    assert got.sfreq == sim.sfreq


def test_replay_reads_the_simulated_file_and_plain_3d_files(tmp_path):
    from skeegvid.online.playback import read_recording

    sim = simulate_vig48(n_days=1, n_trials_per_day=3, random_state=0)
    save_trials(tmp_path / "v.npz", sim.X, sim.y, sim.sfreq)
    raw = read_recording(tmp_path / "v.npz")
    assert len(raw.annotations) == 3
    np.testing.assert_allclose(raw.annotations.duration, [t.shape[1] / sim.sfreq for t in sim.X])
    np.savez(tmp_path / "plain.npz", X=np.zeros((2, 3, 64)), y=np.array(["a", "b"]), sfreq=64.0)
    assert list(read_recording(tmp_path / "plain.npz").annotations.description) == ["a", "b"]


def test_a_recording_holding_a_pickle_is_refused(tmp_path, capsys):
    from skeegvid.online.playback import read_recording

    marker = tmp_path / "marker"
    evil = hostile.pickled_recording(tmp_path / "evil.npz", marker)
    with pytest.raises(ValueError, match="only pickle can read"):
        read_recording(evil)
    code = main(["online", "--model", str(tmp_path / "none"), "--replay", str(evil)])
    assert code == 2 and "only pickle can read" in capsys.readouterr().err
    assert not marker.exists()


def test_an_old_simulate_file_is_refused_with_a_conversion_that_works(tmp_path, monkeypatch):
    sim = simulate_vig48(n_days=1, n_trials_per_day=4, random_state=0)
    old = np.empty(len(sim.X), dtype=object)
    for i, trial in enumerate(sim.X):
        old[i] = trial
    np.savez_compressed(tmp_path / "old.npz", X=old, y=sim.y, day=sim.day, sfreq=sim.sfreq)
    with pytest.raises(ValueError, match="you trust") as info:
        load_trials(tmp_path / "old.npz")
    # the message's command, run on this (trusted) copy, gives a file that loads
    command = re.search(r'python -c "(.*)"', str(info.value)).group(1)
    monkeypatch.chdir(tmp_path)
    exec(command, {})  # noqa: S102 - the library's own instruction, on our own file
    got = load_trials(tmp_path / "converted.npz")
    for a, b in zip(got.X, sim.X):
        np.testing.assert_array_equal(a, b)


def test_trials_files_that_do_not_fit_together(tmp_path):
    np.savez(
        tmp_path / "a.npz",
        X_concat=np.zeros((2, 10)),
        lengths=np.array([4, 4]),
        y=np.array([0, 1]),
        sfreq=64.0,
    )
    with pytest.raises(ValueError, match="do not add up"):
        load_trials(tmp_path / "a.npz")
    np.savez(tmp_path / "b.npz", X=np.zeros((2, 2, 5)), sfreq=64.0)
    with pytest.raises(ValueError, match="needs X"):
        load_trials(tmp_path / "b.npz")
    (tmp_path / "c.npz").write_bytes(b"junk")
    with pytest.raises(ValueError, match="not a .npz"):
        load_trials(tmp_path / "c.npz")
    with pytest.raises(TypeError, match="object arrays"):
        save_trials(tmp_path / "d.npz", [np.zeros((2, 3))], np.array([object()]), 64.0)


def _recipe() -> tuple[list[str], str, list[str]]:
    """The replay recipe of docs/online.md: 'skeegvid simulate', the model snippet, '--replay'."""
    text = DOCS.read_text().split("## From the command line")[1].split("\n## ")[0]
    bash, python = re.findall(r"```(?:bash|python)\n(.*?)```", text, re.S)[:2]
    lines = [ln for ln in bash.splitlines() if ln.startswith("skeegvid ")]
    recipe = [shlex.split(ln)[1:] for ln in lines if "simulate" in ln or "--replay" in ln]
    assert [r[0] for r in recipe] == ["simulate", "online"], recipe
    assert "skeegvid.save(" in python
    return recipe[0], python, recipe[1]


def _tiny(snippet: str) -> str:
    """The docs' model snippet at a tiny size (4 trials, 1 epoch)."""
    sizes = {
        "n_days=2": "n_days=1",
        "n_trials_per_day=48": "n_trials_per_day=4",
        "max_epochs=20": "max_epochs=1, verbose=0, latent_dim=16",
    }
    for old, new in sizes.items():
        assert old in snippet, old
        snippet = snippet.replace(old, new)
    return snippet


def test_the_docs_replay_recipe_runs(tmp_path, monkeypatch, capsys):
    from skeegvid._runtime import TorchThreads

    try:
        from mne_lsl.lsl import library_version

        library_version()
    except Exception as err:  # pragma: no cover - depends on the machine
        pytest.skip(f"liblsl cannot run on this machine: {err}")
    simulate, snippet, online = _recipe()
    # at a tiny size: 1 trial instead of 12 (the replay runs in real time)
    simulate[simulate.index("--trials-per-day") + 1] = "1"
    monkeypatch.chdir(tmp_path)
    assert main(simulate) == 0
    with warnings.catch_warnings(), TorchThreads(1):
        warnings.simplefilter("ignore")
        exec(_tiny(snippet), {})  # noqa: S102 - the docs' own snippet
    assert (tmp_path / online[online.index("--model") + 1]).is_dir()
    capsys.readouterr()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        code = main([*online, "--chunk-size", "32", "-q"])
    out = capsys.readouterr()
    assert code == 0, out.err
    assert "latency (window" in out.out, out.out
