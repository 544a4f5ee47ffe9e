"""Benchmark runner (resumable), the model grid, and the ``skeegvid benchmark`` command."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from sklearn.utils import Bunch

from skeegvid.cli import build_parser, run_benchmark_cli
from skeegvid.evaluation import runner
from skeegvid.evaluation.runner import BUDGETS, _parse_ints, make_estimator, run_benchmark


def _tiny_dataset(seed=0, sfreq=64.0):
    """2 subjects, sessions 01T/02E, class = 12 Hz power on channel 0, 2-s trials."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(2 * sfreq)) / sfreq
    X, y, meta = [], [], []
    for subject in (1, 2):
        for session in ("01T", "02E"):
            for i in range(16):
                label = i % 2
                x = rng.standard_normal((3, len(t)))
                x[0] += 3.0 * label * np.sin(2 * np.pi * 12 * t + rng.uniform(0, 6))
                X.append(x)
                y.append(label)
                meta.append({"subject": subject, "session": session, "run": "0"})
    return Bunch(
        X=np.stack(X), y=np.array(y), metadata=pd.DataFrame(meta), name="tiny", sfreq=sfreq
    )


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

    monkeypatch.setitem(runner.PROTOCOLS, "pooled", boom)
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
    args = build_parser().parse_args(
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
            "--stop-by",
            "19:05",
            "--report-only",
        ]
    )
    assert args.func is run_benchmark_cli
    assert (args.dataset, args.protocol, args.budget, args.device, args.stop_by) == (
        "sim",
        "loso",
        "paper",
        "cuda",
        "19:05",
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


def test_cpu_budget_channel_scaling_and_ce_only_objective():
    est = make_estimator("eegnet", pretrain=True, seed=0, sfreq=250.0, budget="cpu")
    params = est.get_params()
    assert params["classifier__max_epochs"] == 150 and params["classifier__patience"] == 10
    assert params["classifier__lr"] == params["classifier__pretrain__lr"] == 1e-3
    # Standardisation happens inside the estimators, on the training events only.
    assert params["classifier__scaling"] == params["classifier__pretrain__scaling"] == "channel"
    assert [n for n, _ in est.named_steps["preprocessing"].steps][-1] == "standardize"
    assert type(est.named_steps["preprocessing"].named_steps["standardize"]).__name__ == (
        "FunctionTransformer"
    )
    ce = make_estimator("eegnet", pretrain=True, seed=0, sfreq=250.0, objective="ce")
    pre = ce.get_params()["classifier__pretrain"]
    assert (pre.lambda_latent, pre.lambda_cos, pre.lambda_var, pre.lambda_cov) == (0, 0, 0, 0)
    assert pre.lambda_cls == 0.1
    with pytest.raises(ValueError, match="objective"):
        make_estimator("eegnet", pretrain=True, seed=0, sfreq=250.0, objective="latent")


def test_runner_records_epochs_and_runs_the_compute_matched_arm(tmp_path, capsys):
    data = _tiny_dataset(sfreq=100.0)  # above the 45 Hz low-pass; 2 windows per trial
    kw = dict(
        models="eegnet",
        seeds="0",
        out=tmp_path,
        verbose=False,
        max_epochs=3,
        patience=2,
        raise_errors=True,
    )
    frame = run_benchmark(data, "pooled", pretrain="all", **kw)
    assert capsys.readouterr().out == ""  # no epoch log unless asked for
    runs = frame[frame.subject == "all"].set_index("pretrain")
    assert list(runs.index) == ["no", "yes", "matched"]
    tlp, matched = runs.loc["yes"], runs.loc["matched"]
    assert 1 <= tlp.stage1_best_epoch <= tlp.stage1_epochs <= 3
    assert 1 <= tlp.stage2_best_epoch <= tlp.stage2_epochs <= 3
    assert np.isnan(runs.loc["no"].stage1_epochs)
    # The matched plain run trains as many epochs as the Stage 1 run's two stages together.
    assert matched.max_epochs == tlp.stage1_epochs + tlp.stage2_epochs == matched.stage2_epochs
    assert str(matched.hit_max_epochs) == "True" and matched.objective == "-"
    assert tlp.objective == "full"


def test_cli_verbose_prints_both_stages_epoch_logs(tmp_path, monkeypatch, capsys):
    data = _tiny_dataset(sfreq=100.0)
    # the command line names a dataset; serve the tiny one in its place
    monkeypatch.setattr(runner, "_resolve_dataset", lambda *args: (data, "tiny", 100.0, None))
    args = build_parser().parse_args(
        ["benchmark", "--models", "eegnet", "--pretrain", "yes", "--seeds", "0"]
        + ["--max-epochs", "2", "--patience", "2", "--raise-errors", "-v"]
        + ["--out", str(tmp_path)]
    )
    assert args.verbose
    assert run_benchmark_cli(args) == 0
    out = capsys.readouterr().out
    # skorch's table, once per stage: a header and one row per epoch
    assert out.count("train_loss") == 2
    assert sum(line.split()[:1] in (["1"], ["2"]) for line in out.splitlines()) == 4
    assert len(pd.read_csv(tmp_path / "results.csv").query("subject == 'all'")) == 1


def test_parse_stop_by_reads_a_clock_time_or_an_iso_time():
    from datetime import datetime

    from skeegvid.evaluation.runner import parse_stop_by

    now = datetime(2026, 12, 17, 18, 0)
    assert parse_stop_by("19:05", now=now) == datetime(2026, 12, 17, 19, 5)
    assert parse_stop_by("2026-12-18T07:30", now=now) == datetime(2026, 12, 18, 7, 30)
    # a clock time already passed today means tomorrow (a queue started before midnight)
    assert parse_stop_by("17:59", now=now) == datetime(2026, 12, 18, 17, 59)
    assert parse_stop_by("00:55", now=datetime(2026, 12, 31, 22, 24)) == datetime(2027, 1, 1, 0, 55)
    # the minute the clock reads now is due (``--stop-by $(date +%H:%M)``), not tomorrow
    assert parse_stop_by("18:00", now=datetime(2026, 12, 17, 18, 0, 40)) == datetime(
        2026, 12, 17, 18, 0
    )
    with pytest.raises(ValueError, match="'soon' is not a time"):
        parse_stop_by("soon", now=now)


def test_stop_by_starts_no_run_that_would_end_after_it(tmp_path, monkeypatch, capsys):
    from datetime import datetime, timedelta

    data = _tiny_dataset()
    kw = dict(models="tsrl", out=tmp_path, verbose=True, raise_errors=True)
    run_benchmark(data, "pooled", seeds="0", **kw)
    csv = tmp_path / "results.csv"
    frame = pd.read_csv(csv, keep_default_na=False)  # "n/a" (the anchors' arm) stays
    frame["fit_time"] = 7200.0  # as if each tsrl fit took two hours
    frame.to_csv(csv, index=False)

    fitted = []
    real = runner.PROTOCOLS["pooled"]

    def counting(loaded, factory, **kwargs):
        fitted.append((kwargs["model_name"], kwargs["seeds"]))
        return real(loaded, factory, **kwargs)

    monkeypatch.setitem(runner.PROTOCOLS, "pooled", counting)
    capsys.readouterr()
    soon = datetime.now() + timedelta(hours=1)
    # tsrl seeds 1-2 would take 2 h each: not started; csp never ran: it starts
    run_benchmark(data, "pooled", seeds="0-2", stop_by=soon, **{**kw, "models": "tsrl,csp"})
    assert fitted == [("csp", [0]), ("csp", [1]), ("csp", [2])]
    err = capsys.readouterr().err
    assert "tsrl pretrain=n/a seed=1: not started (stop-by" in err and "expected 120 min" in err
    assert "2 runs not started before the stop-by time" in err
    assert f"stop-by {soon:%Y-%m-%d %H:%M})." in err.splitlines()[0]
    # with time to spare they run, from where the file stopped
    fitted.clear()
    later = datetime.now() + timedelta(hours=3)
    run_benchmark(data, "pooled", seeds="0-2", stop_by=later, **kw)
    assert fitted == [("tsrl", [1]), ("tsrl", [2])]
    # a stop-by time already passed starts nothing, measured or not
    fitted.clear()
    run_benchmark(data, "pooled", seeds="3", stop_by=datetime.now(), **{**kw, "models": "csp"})
    assert fitted == []


def test_plan_runs_puts_each_compute_matched_run_after_its_stage1_run():
    from skeegvid.evaluation.grid import plan_runs

    plan = list(
        plan_runs(
            ["eegnet", "tsrl"], "all", [0], [0.1, 0.0], ["rope"], ["full"], ["train"], ["1"], [1, 2]
        )
    )
    eegnet = [run[:2] + run[3:4] + run[8:] for run in plan if run[0] == "eegnet"]
    # per fold: plain, the Stage 1 variants (lambda_cls as results.csv writes it; "-" for
    # none), then the compute-matched run, which reads its paired Stage 1 run's epochs
    assert eegnet == [
        ("eegnet", "no", "-", 1),
        ("eegnet", "yes", "0.1", 1),
        ("eegnet", "yes", "0", 1),
        ("eegnet", "matched", "-", 1),
    ] + [
        ("eegnet", "no", "-", 2),
        ("eegnet", "yes", "0.1", 2),
        ("eegnet", "yes", "0", 2),
        ("eegnet", "matched", "-", 2),
    ]
    # an anchor has no arms ("n/a"): one run per fold
    assert [run[:2] + run[8:] for run in plan if run[0] == "tsrl"] == [
        ("tsrl", "n/a", 1),
        ("tsrl", "n/a", 2),
    ]


def test_paper_budget_matched_arm_keeps_the_patience_and_records_its_early_stop(tmp_path):
    from skeegvid.evaluation.grid import Arm, Run

    data = _tiny_dataset(sfreq=100.0)
    kw = dict(models="eegnet", seeds="0", verbose=False, max_epochs=6, raise_errors=True)
    paper = run_benchmark(
        data, "pooled", pretrain="all", budget="paper", patience=1, out=tmp_path / "p", **kw
    )
    runs = paper[paper.subject == "all"].set_index("pretrain")
    tlp, matched = runs.loc[Arm.TLP], runs.loc[Arm.MATCHED]
    assert matched.max_epochs == tlp.stage1_epochs + tlp.stage2_epochs
    assert matched.patience == 1  # the budget's patience, as the Stage 1 run's stages
    assert str(matched.early_stopped) == str(matched.stage2_epochs < matched.max_epochs)
    assert str(runs.loc[Arm.PLAIN].early_stopped) == str(runs.loc[Arm.PLAIN].stage2_epochs < 6)
    # quick and cpu keep the committed meaning: every epoch runs, the best one restored
    quick = run_benchmark(data, "pooled", pretrain="all", budget="quick", out=tmp_path / "q", **kw)
    q = quick[quick.subject == "all"].set_index("pretrain").loc["matched"]
    assert q.patience == q.max_epochs == q.stage2_epochs and str(q.early_stopped) == "False"
    assert Run("m", Arm.MATCHED, 0, "-", "-", "-", "train", "1", "all").key("d", "p", "b")[3] == (
        "matched"
    )
