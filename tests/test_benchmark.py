"""Benchmark runner (resumable) and report generator."""

from __future__ import annotations

import argparse

import numpy as np
import pandas as pd
import pytest
from sklearn.utils import Bunch

from skeegvid import benchmark
from skeegvid.benchmark import (
    BUDGETS,
    _parse_ints,
    add_benchmark_parser,
    make_estimator,
    make_report,
    run_benchmark,
)
from skeegvid.protocols import RESULT_COLUMNS


def _row(protocol, model, pretrain, seed, subject, win, trial, **kw):
    row = dict.fromkeys(RESULT_COLUMNS)
    row.update(
        dataset="bciciv2b",
        protocol=protocol,
        model=model,
        pretrain=pretrain,
        seed=seed,
        subject=subject,
        n_train_trials=100,
        n_test_trials=50,
        n_train_windows=400,
        n_test_windows=200,
        window_accuracy=win,
        trial_accuracy=trial,
        fit_time=1.0,
        lambda_cls="0.1" if pretrain == "yes" else "-",
        predictor="rope" if pretrain == "yes" else "-",
        budget="quick",
    )
    row.update(kw)
    return row


@pytest.fixture
def results_csv(tmp_path):
    rows = []
    plain = {"all": [0.70, 0.71, 0.72], "1": [0.60] * 3, "2": [0.80] * 3}
    tlp = {"all": [0.72, 0.74, 0.70], "1": [0.65, 0.55, 0.62], "2": [0.81, 0.82, 0.79]}
    trial_plain, trial_tlp = [0.75] * 3, [0.80, 0.78, 0.74]
    for seed in range(3):
        for subject in ("all", "1", "2"):
            tp = trial_plain[seed] if subject == "all" else plain[subject][seed]
            tt = trial_tlp[seed] if subject == "all" else tlp[subject][seed]
            rows.append(_row("pooled", "eegnet", "no", seed, subject, plain[subject][seed], tp))
            rows.append(_row("pooled", "eegnet", "yes", seed, subject, tlp[subject][seed], tt))
        rows.append(_row("pooled", "tsrl", "n/a", seed, "all", np.nan, 0.716))
    for seed in range(2):
        for subject in ("1", "2"):
            rows.append(_row("within", "eegvid", "no", seed, subject, 0.60, 0.62))
            rows.append(_row("within", "eegvid", "yes", seed, subject, 0.66, 0.70))
    path = tmp_path / "results.csv"
    pd.DataFrame(rows).to_csv(path, index=False)
    return path


def _line(text, *starts):
    return [ln for ln in text.splitlines() if all(s in ln for s in starts)]


def test_report_numbers_and_k_of_n(results_csv, tmp_path):
    report = make_report(results_csv, tmp_path / "report")
    text = report.read_text()
    assert (tmp_path / "report" / "gains.png").read_bytes()[:4] == b"\x89PNG"
    # main table: mean ± sd over seeds next to the study's numbers
    (plain,) = _line(text, "| eegnet | no |")
    assert "71.00 ± 1.00" in plain and "75.00 ± 0.00" in plain and "70.01 ± 0.19" in plain
    (tlp,) = _line(text, "| eegnet | yes |")
    assert "72.00 ± 2.00" in tlp and "77.33 ± 3.06" in tlp and "76.42 (= 70.01 + 6.41)" in tlp
    (anchor,) = _line(text, "| tsrl |")
    assert "71.60" in anchor and "| – |" in anchor
    # paired Stage 1 change: window deltas +2, +3, -2 points
    (gain,) = _line(text, "| eegnet | λ=0.1, rope |")
    cells = [c.strip() for c in gain.strip("|").split("|")]
    assert cells[2] == "+1.00 ± 2.65" and cells[3] == "2 of 3"  # window, over seeds
    assert cells[4] == "+2.33 ± 3.06" and cells[5] == "2 of 3"  # trial, over seeds
    assert cells[6] == "4 of 6"  # (seed, subject) pairs, window
    assert cells[7] == "2 of 2"  # subjects (averaged over seeds), window
    assert cells[9] == "+2.00, +3.00, -2.00" and cells[10] == "+6.41"
    # subject-wise protocol: mean over subjects, study's TLP number and gain
    (within,) = _line(text, "| eegvid | yes |")
    assert "66.00 ± 0.00" in within and "73.18" in within
    (within_gain,) = _line(text, "| eegvid | λ=0.1, rope |")
    assert "+6.00 ± 0.00" in within_gain and "+6.31" in within_gain


def _tiny_dataset(seed=0):
    """2 subjects, sessions 01T/02E, class = 12 Hz power on channel 0, 64 Hz."""
    rng = np.random.default_rng(seed)
    t = np.arange(128) / 64.0
    X, y, meta = [], [], []
    for subject in (1, 2):
        for session in ("01T", "02E"):
            for i in range(16):
                label = i % 2
                x = rng.standard_normal((3, 128))
                x[0] += 3.0 * label * np.sin(2 * np.pi * 12 * t + rng.uniform(0, 6))
                X.append(x)
                y.append(label)
                meta.append({"subject": subject, "session": session, "run": "0"})
    return Bunch(X=np.stack(X), y=np.array(y), metadata=pd.DataFrame(meta), name="tiny", sfreq=64.0)


def test_runner_resumes_and_skips_existing_keys(tmp_path, monkeypatch, capsys):
    data = _tiny_dataset()
    kw = dict(models="tsrl,csp-win", seeds="0", out=tmp_path, verbose=True)
    first = run_benchmark(data, "pooled", **kw)
    assert len(first) == 2 * 3  # two runs x (all + 2 subjects)
    assert set(first.model) == {"tsrl", "csp-win"} and set(first.pretrain) == {"n/a"}
    overall = first[first.subject == "all"].set_index("model")
    assert overall.loc["tsrl", "trial_accuracy"] > 0.8
    assert overall.loc["csp-win", "n_test_windows"] == 2 * overall.loc["csp-win", "n_test_trials"]
    assert (tmp_path / "results.json").is_file()

    def boom(*args, **kwargs):
        raise AssertionError("a finished run was fitted again")

    monkeypatch.setitem(benchmark.PROTOCOLS, "pooled", boom)
    capsys.readouterr()
    again = run_benchmark(data, "pooled", raise_errors=True, **kw)
    assert len(again) == len(first)
    assert "2 already in" in capsys.readouterr().err
    monkeypatch.undo()
    more = run_benchmark(data, "pooled", **{**kw, "seeds": "0,1"})
    assert len(more) == 2 * len(first) and sorted(more.seed.unique()) == [0, 1]
    pd.testing.assert_frame_equal(more.iloc[: len(first)], first)


def test_runner_within_and_loso_resume_per_subject(tmp_path):
    data = _tiny_dataset()
    within = run_benchmark(data, "within", models="tsrl", seeds="0", out=tmp_path, verbose=False)
    assert list(within.fold) == ["1", "2"] and list(within.subject) == ["1", "2"]
    loso = run_benchmark(
        data, "loso", models="tsrl", seeds="0", subjects="2", out=tmp_path, verbose=False
    )
    held = loso[loso.protocol == "loso"]
    assert list(held.subject) == ["2"] and held.n_test_trials.iloc[0] == 32
    assert held.n_train_trials.iloc[0] == 32  # subject 1, both sessions


def test_cli_parser_and_report_only(results_csv, tmp_path):
    parser = argparse.ArgumentParser()
    add_benchmark_parser(parser.add_subparsers(dest="command"))
    args = parser.parse_args(
        [
            "benchmark",
            "--dataset",
            "sim",
            "--protocol",
            "loso",
            "--models",
            "eegnet,tsrl",
            "--seeds",
            "0-4",
            "--budget",
            "paper",
            "--lambda-cls",
            "0,0.1",
            "--predictor",
            "rope,gru",
            "--out",
            str(results_csv.parent),
            "--device",
            "cuda",
            "--report-only",
        ]
    )
    assert args.func is benchmark.run_benchmark_cli
    assert (args.dataset, args.protocol, args.budget, args.device) == (
        "sim",
        "loso",
        "paper",
        "cuda",
    )
    assert args.func(args) == 0
    assert (results_csv.parent / "report.md").is_file()


def test_make_estimator_budgets_and_ablation_params():
    est = make_estimator(
        "eegnet",
        pretrain=True,
        seed=3,
        sfreq=250.0,
        budget="paper",
        lambda_cls=0.3,
        predictor="gru",
    )
    params = est.get_params()
    assert params["classifier__max_epochs"] == BUDGETS["paper"]["max_epochs"] == 10_000
    assert params["classifier__patience"] == 100
    assert params["classifier__pretrain__lambda_cls"] == 0.3
    assert params["classifier__pretrain__predictor"] == "gru"
    assert params["classifier__pretrain__random_state"] == 3
    assert params["classifier__window_size"] == 250
    est.set_params(classifier__pretrain__lambda_cls=0.0)  # GridSearchCV-able
    plain = make_estimator("deep4", pretrain=False, seed=0, sfreq=250.0)
    assert plain.get_params()["classifier__pretrain"] is False
    assert plain.get_params()["classifier__max_epochs"] == BUDGETS["quick"]["max_epochs"]
    with pytest.raises(ValueError, match="Unknown model"):
        make_estimator("resnet", pretrain=False, seed=0, sfreq=250.0)
    with pytest.raises(ValueError, match="Unknown models"):
        run_benchmark(_tiny_dataset(), "pooled", models="resnet")


def test_parse_ints():
    assert _parse_ints("0-4") == [0, 1, 2, 3, 4]
    assert _parse_ints("1,3,5-6") == [1, 3, 5, 6]
    assert _parse_ints(None) is None
