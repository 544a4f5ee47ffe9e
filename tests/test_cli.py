import json
import os
import subprocess
import sys

import pytest
import torch

from skeegvid.cli import build_parser, main


@pytest.mark.parametrize(
    "command", [[], ["demo"], ["simulate"], ["benchmark"], ["fit"], ["predict"]]
)
def test_every_subcommand_has_help(command, capsys):
    with pytest.raises(SystemExit) as exit_info:
        build_parser().parse_args([*command, "--help"])
    assert exit_info.value.code == 0
    assert "usage: skeegvid" in capsys.readouterr().out


def _help(command, capsys) -> str:
    with pytest.raises(SystemExit):
        build_parser().parse_args([*command, "--help"])
    # argparse wraps lines; compare with single spaces.
    return " ".join(capsys.readouterr().out.split())


def test_help_shows_the_defaults(capsys):
    demo = _help(["demo"], capsys)
    for text in [
        "--days DAYS recording days (last = test) (default: 3; with --smoke: 2)",
        "max epochs of each stage (default: 40; with --smoke: 4)",
        "--threads N torch threads (default: 1,",
        "--seed SEED random seed (default: 0)",
        "output folder (default: skeegvid-demo)",
        "Stage 2 learning rate (default: 0.0003)",
    ]:
        assert text in demo, text
    assert "(default: None)" not in demo and "(default: False)" not in demo
    assert "cues per recording day (default: 96)" in _help(["simulate"], capsys)
    benchmark = _help(["benchmark"], capsys)
    assert "--dataset {bciciv2b,sim} (default: bciciv2b)" in benchmark
    assert benchmark.count("(default:") >= 5 and "(default: None)" not in benchmark


def test_help_does_not_import_torch(tmp_path):
    code = (
        "import sys\n"
        "from skeegvid.cli import main\n"
        "try:\n    main(['--help'])\nexcept SystemExit:\n    pass\n"
        "assert 'torch' not in sys.modules and 'braindecode' not in sys.modules\n"
    )
    env = dict(os.environ, MPLCONFIGDIR=str(tmp_path))
    subprocess.run([sys.executable, "-c", code], check=True, env=env, capture_output=True)


def _capture_config(monkeypatch, argv):
    import skeegvid.demo

    seen = {}

    def fake_run_demo(cfg):
        seen["cfg"] = cfg
        return {"models": {}, "chance": {"top1": 0.0, "top5": 0.0}}

    monkeypatch.setattr(skeegvid.demo, "run_demo", fake_run_demo)
    assert main(["demo", *argv, "-q"]) == 0
    return seen["cfg"]


def test_smoke_shrinks_and_explicit_flags_win(monkeypatch, capsys):
    from skeegvid.demo import SMOKE, DemoConfig

    full = _capture_config(monkeypatch, [])
    assert full == DemoConfig(verbose=0)
    assert full.threads == 1 and not full.smoke
    smoke = _capture_config(monkeypatch, ["--smoke"])
    assert smoke.smoke and {k: getattr(smoke, k) for k in SMOKE} == SMOKE
    assert smoke == DemoConfig.smoke_test(verbose=0)
    mixed = _capture_config(monkeypatch, ["--smoke", "--epochs", "7", "--threads", "0"])
    assert mixed.max_epochs == 7 and mixed.n_days == SMOKE["n_days"]
    assert mixed.threads is None  # 0 = leave torch's threads alone
    capsys.readouterr()


def test_tiny_demo_quiet_prints_only_the_table(tmp_path, capsys, monkeypatch):
    import matplotlib

    def no_backend_switch(*args, **kwargs):
        raise AssertionError("the demo must not switch the matplotlib backend")

    monkeypatch.setattr(matplotlib, "use", no_backend_switch)
    out = tmp_path / "demo"
    threads = torch.get_num_threads()
    code = main(["demo", "--smoke", "--epochs", "1", "--out", str(out), "-q"])
    assert code == 0
    assert torch.get_num_threads() == threads  # restored after the demo
    results = json.loads((out / "results.json").read_text())
    assert set(results["models"]) == {"EEG-VID w/o Stage 1", "EEG-VID"}
    assert results["models"]["EEG-VID"]["stage1_epochs"] == 1
    assert results["models"]["EEG-VID w/o Stage 1"]["stage1_epochs"] == 0
    assert results["torch_threads"] == 1 and results["config"]["smoke"] is True
    assert 0 <= results["selection"]["window_selection_accuracy"] <= 1
    assert results["selection"]["chance"] == pytest.approx(0.25)
    for name in ("demo.png", "selection.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    printed = capsys.readouterr()
    lines = [line for line in printed.out.splitlines() if line.strip()]
    assert lines[0].startswith("| model (cross-day test) | Top-1 window")
    assert not any("epoch" in line or "thread" in line for line in lines), lines


def test_smoke_demo_shows_progress_and_threads(tmp_path, capsys):
    out = tmp_path / "demo"
    assert main(["demo", "--smoke", "--epochs", "2", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "Using 1 torch thread (the default" in text and "--threads N" in text
    assert "Smoke size" in text
    for stage in ("[EEG-VID w/o Stage 1] Stage 2", "[EEG-VID] Stage 1", "[EEG-VID] Stage 2"):
        assert f"{stage}  epoch 1/2  train " in text, stage
        assert f"{stage}  up to 2 epochs (early stopping may end it sooner" in text, stage
    assert " left" in text and " elapsed" in text
    assert "| EEG-VID |" in text and "Wrote " in text


# ------------------------------------------------------------ fit and predict (issue 37)
def _trials_npz(path, *, ragged: bool, labels: bool = True):
    """24 planted trials of 4-5 s at 128 Hz, as `skeegvid fit` reads them."""
    import numpy as np
    from _data import planted_trials

    X, y = planted_trials(n_trials=24, n_windows=5, window=128, strength=2.0, seed=3)
    arrays = {"sfreq": np.float64(128.0), "ch_names": np.array(["C3", "Cz", "C4"])}
    if labels:
        arrays["y"] = np.array(["left", "right"])[y]
    if ragged:  # variable-length trials end to end, with their lengths
        trials = [x[:, : 128 * (4 + i % 2)] for i, x in enumerate(X)]
        arrays["X_concat"] = np.concatenate(trials, axis=1)
        arrays["lengths"] = np.array([t.shape[1] for t in trials])
    else:
        arrays["X"] = X
    np.savez(path, **arrays)
    return path


def test_fit_predict_and_load_give_the_same_predictions(tmp_path, capsys):
    import csv

    import numpy as np

    from skeegvid.cli_model import read_trials
    from skeegvid.persistence import load

    data = _trials_npz(tmp_path / "rec.npz", ragged=True)
    model = tmp_path / "model"
    argv = ["fit", "--data", str(data), "--model", "eegvid", "--out", str(model)]
    assert main([*argv, "--epochs", "2", "--patience", "2", "-q"]) == 0
    out = capsys.readouterr().out
    assert "Stage 1 + Stage 2" in out and f"Saved to {model}" in out, out
    table = tmp_path / "pred.csv"
    assert main(["predict", "--model", str(model), "--data", str(data), "--out", str(table)]) == 0
    assert "24 trials predicted; accuracy" in capsys.readouterr().err
    rows = list(csv.DictReader(table.open()))
    assert [r["trial"] for r in rows] == [str(i) for i in range(24)]
    assert set(rows[0]) == {"trial", "prediction", "p_left", "p_right", "true"}
    trials = read_trials(data)
    assert [x.shape[1] for x in trials.X[:2]] == [512, 640]  # the lengths were kept
    loaded = load(model)
    assert [r["prediction"] for r in rows] == list(loaded.predict(trials.X))
    proba = np.array([[float(r["p_left"]), float(r["p_right"])] for r in rows])
    np.testing.assert_allclose(proba, loaded.predict_proba(trials.X), atol=1e-6)


def test_fit_reads_3d_trials_and_predict_needs_no_labels(tmp_path, capsys):
    data = _trials_npz(tmp_path / "rec.npz", ragged=False)
    model = tmp_path / "plain.zip"
    argv = ["fit", "--data", str(data), "--model", "eegnet", "--no-pretrain", "--out", str(model)]
    assert main([*argv, "--epochs", "1", "-q"]) == 0
    assert "Stage 2 only" in capsys.readouterr().out and model.is_file()
    unlabelled = _trials_npz(tmp_path / "new.npz", ragged=False, labels=False)
    assert main(["predict", "--model", str(model), "--data", str(unlabelled)]) == 0
    printed = capsys.readouterr()
    assert printed.out.splitlines()[0] == "trial,prediction,p_left,p_right"
    assert len(printed.out.splitlines()) == 25 and "accuracy" not in printed.err


def test_fit_causal_trains_as_online_decodes(tmp_path, capsys):
    from skeegvid.persistence import load

    data = _trials_npz(tmp_path / "rec.npz", ragged=False)
    model = tmp_path / "live.zip"
    argv = ["fit", "--data", str(data), "--model", "eegnet", "--no-pretrain", "--out", str(model)]
    assert main([*argv, "--causal", "--epochs", "1", "-q"]) == 0
    bandpass = load(model)["preprocessing"].named_steps["bandpass"]
    assert type(bandpass).__name__ == "CausalBandPass"


def test_fit_input_errors_are_one_line(tmp_path, capsys):
    import numpy as np

    unlabelled = _trials_npz(tmp_path / "new.npz", ragged=False, labels=False)
    bad = tmp_path / "bad.npz"
    np.savez(bad, X_concat=np.zeros((3, 100)), lengths=np.array([40, 40]), sfreq=100.0, y=[0, 1])
    pickled = tmp_path / "pickled.npz"
    ragged = np.empty(2, dtype=object)
    ragged[:] = [np.zeros((3, 10)), np.zeros((3, 12))]
    np.savez(pickled, X=ragged, sfreq=1.0)
    for data, message in [
        (unlabelled, "has no labels 'y'"),
        (bad, "lengths do not add up"),
        (pickled, "stores an object array, which only pickle can read"),
        (tmp_path / "missing.npz", "no such file"),
    ]:
        argv = ["fit", "--data", str(data), "--out", str(tmp_path / "m"), "-q"]
        with pytest.raises(SystemExit) as exit_info:
            main(argv)
        assert exit_info.value.code == 2
        err = capsys.readouterr().err
        assert message in err and "Traceback" not in err, err
        # one line, but for the pickle refusal, which adds the command that converts a copy
        assert len(err.strip().splitlines()) == (1 if data != pickled else 3), err


@pytest.mark.realdata
def test_fit_and_predict_on_the_local_2b_export(tmp_path, capsys):
    from skeegvid.config import data_dir

    try:
        data_dir(subfolder="bciciv2b")
    except FileNotFoundError:
        pytest.skip("BCI IV-2b export (../shared/data or SKEEGVID_DATA) absent")
    model = tmp_path / "m.zip"
    argv = ["fit", "--data", "bciciv2b", "--subjects", "1", "--sessions", "01T", "--model"]
    assert main([*argv, "eegnet", "--epochs", "1", "--out", str(model), "-q"]) == 0
    assert "on 120 trials at 250 Hz" in capsys.readouterr().out
    argv = ["predict", "--dataset", "bciciv2b", "--subjects", "1", "--sessions", "02T"]
    assert main([*argv, "--model", str(model)]) == 0
    assert "120 trials predicted; accuracy" in capsys.readouterr().err
