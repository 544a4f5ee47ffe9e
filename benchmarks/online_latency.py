"""Online decoding: per-window latency, and online vs offline accuracy on a replayed session.

Per-window latency is measured from the moment the decoder receives the chunk
that completes a window (its last sample) to the decision, causal
preprocessing included, at 1 torch thread, for EEG-VID and EEGNet, beside
braindecode's ``EEGClassifier(EEGNet)`` deciding the same preprocessed windows
(its ``predict_proba`` on one window, no preprocessing: its own best case) and
skeegvid's offline ``predict_proba`` on one 1-s window (causal preprocessing
included), all in the same run.

Accuracy: both models trained as deployed, behind
``make_preprocessing(sfreq, causal=True)`` (the chain the decoder runs), with
the same budget (``--budget``, default ``cpu``: up to 150 epochs, early stopping
with patience 10 on a validation split, lr 1e-3), on BCI IV-2b sessions 01T-03T
of one subject, then session 04E replayed:

- offline: ``score_windows`` / ``score`` on the 04E epochs, through the same
  causal pipeline (each epoch filtered from a fresh state);
- online: 04E laid end to end (1 s of zeros between trials) and pushed through
  :class:`skeegvid.online.OnlineDecoder` chunk by chunk (the same causal chain,
  run over the whole replay; windows from each trial's marker), as fast as it
  goes: the real-time factor;
- live: the first trials played through ``mne_lsl.player.PlayerLSL`` on
  localhost (player in a child process) and decoded from the LSL stream.

Without the 2b data the same runs on simulated trials. Writes
``online_latency.json`` and ``online_latency.md``::

    python benchmarks/online_latency.py                 # 2b subject 1 if present
    python benchmarks/online_latency.py --smoke         # seconds, simulated, 2 epochs
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import torch


def _data(smoke: bool, subject: int):
    from skeegvid.datasets import load_bciciv2b

    if not smoke:
        try:
            X, y, meta = load_bciciv2b(subjects=[subject])
            train = meta["session"].isin(["01T", "02T", "03T"]).to_numpy()
            test = (meta["session"] == "04E").to_numpy()
            what = f"BCI IV-2b subject {subject} (01T-03T -> 04E)"
            return what, 250.0, X, y, train, test
        except FileNotFoundError:
            pass
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    from _data import planted_trials

    X, y = planted_trials(48 if smoke else 160, 3, 4, 250, strength=0.5, seed=0)
    X = X.astype(np.float64) * 1e-5
    train = np.arange(len(y)) < 0.75 * len(y)
    return "simulated planted trials", 250.0, X, y, train, ~train


def _budget(args) -> dict:
    """One training budget for both models: the named one, its epoch cap overridable."""
    from skeegvid.evaluation.grid import BUDGETS

    b = BUDGETS[args.budget]
    max_epochs = 2 if args.smoke else (args.max_epochs or b["max_epochs"])
    patience = min(b["patience"], max_epochs)
    return {"name": args.budget, "max_epochs": max_epochs, "patience": patience, "lr": b["lr"][1]}


def _fit(name: str, sfreq: float, X, y, budget: dict):
    from skeegvid import EEGVIDClassifier, make_pipeline, make_preprocessing

    module = "eegvid" if name == "EEG-VID" else "EEGNetv4"
    clf = EEGVIDClassifier(
        module,
        sfreq=sfreq,
        max_epochs=budget["max_epochs"],
        patience=budget["patience"],
        lr=budget["lr"],
        pretrain=False,
        verbose=0,
        random_state=0,
    )
    # trained as deployed: the causal chain OnlineDecoder runs, not the zero-phase default
    pipe = make_pipeline(make_preprocessing(sfreq, causal=True), clf)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t0 = time.perf_counter()
        pipe.fit(X, y)
    return pipe, time.perf_counter() - t0


def _timeit(fn, n: int) -> dict:
    for _ in range(5):
        fn()
    ts = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    ts = np.array(ts) * 1e3
    return {"n": n, "median_ms": float(np.median(ts)), "p95_ms": float(np.percentile(ts, 95))}


def _braindecode(X_win, y_win, sfreq, epochs):
    """braindecode's EEGClassifier(EEGNet) on preprocessed 1-s windows."""
    from braindecode import EEGClassifier
    from braindecode.models import EEGNet

    codes = np.unique(y_win, return_inverse=True)[1]
    clf = EEGClassifier(
        EEGNet,
        module__n_chans=X_win.shape[1],
        module__n_outputs=2,
        module__n_times=X_win.shape[2],
        max_epochs=epochs,
        train_split=None,
        batch_size=64,
        optimizer=torch.optim.AdamW,
        lr=1e-3,
        verbose=0,
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        clf.fit(X_win.astype(np.float32), codes)
    return clf


def run(args) -> dict:
    from skeegvid.online import offline_reference, replay, trials_to_raw

    torch.set_num_threads(1)
    what, sfreq, X, y, train, test = _data(args.smoke, args.subject)
    L = int(sfreq)
    budget = _budget(args)
    raw = trials_to_raw(X[test], y[test], sfreq, ch_names=["C3", "Cz", "C4"], gap=1.0)
    out = {"data": what, "n_train": int(train.sum()), "n_test": int(test.sum()), "models": {}}
    out["budget"] = budget
    pipes = {}
    for name in ("EEG-VID", "EEGNet"):
        pipe, fit_s = _fit(name, sfreq, X[train], y[train], budget)
        pipes[name] = pipe
        clf = pipe[-1]
        res = replay(pipe, raw, realtime=False, align="markers", trial_windows=4, chunk_size=10)
        ref = offline_reference(res.decoder, res.windows)
        online = np.array([d.proba for d in res.windows])
        trial = X[test][:1, :, :L]
        out["models"][name] = {
            "fit_s": fit_s,
            "n_epochs": int(clf.n_epochs_),
            "selected_epoch": int(clf.selected_epoch_),
            "online_latency": res.latency,
            "offline_predict_proba_1s_window_with_preprocessing": _timeit(
                lambda p=pipe, t=trial: p.predict_proba(t), 30 if args.smoke else 100
            ),
            "offline_window_accuracy": float(pipe.score_windows(X[test], y[test])),
            "offline_trial_accuracy": float(pipe.score(X[test], y[test])),
            "online_window_accuracy": res.window_accuracy,
            "online_trial_accuracy": res.trial_accuracy,
            "online_vs_offline_causal_max_abs_proba_diff": float(np.abs(online - ref).max()),
            "n_windows": len(res.windows),
            "n_trials": len(res.trials),
            "stream_s": res.duration_s,
            "compute_s": res.compute_s,
            "realtime_factor": res.realtime_factor,
            "accelerated": bool(res.decoder.model.accelerated),
        }
        print(name, json.dumps(out["models"][name], default=float), flush=True)
    # braindecode's EEGClassifier on the same (causally preprocessed) windows; for its
    # latency only (its accuracy is not reported), so a few epochs are enough
    pp = pipes["EEGNet"][:-1]
    Xw = pp.transform(X[train])
    n_win = Xw.shape[2] // L
    Xw = Xw[:, :, : n_win * L].reshape(len(Xw), 3, n_win, L).transpose(0, 2, 1, 3).reshape(-1, 3, L)
    bd = _braindecode(Xw, np.repeat(y[train], n_win), sfreq, min(budget["max_epochs"], 8))
    windows = pp.transform(X[test][:20])[:, :, :L].astype(np.float32)
    it = iter(range(10**9))
    out["braindecode_EEGClassifier_EEGNet_predict_proba_1_window"] = _timeit(
        lambda: bd.predict_proba(windows[next(it) % len(windows)][None]), 30 if args.smoke else 300
    )
    # live: PlayerLSL on localhost, player in a child process
    n_live = 3 if args.smoke else args.live_trials
    live_raw = trials_to_raw(
        X[test][:n_live], y[test][:n_live], sfreq, ch_names=["C3", "Cz", "C4"], gap=1.0
    )
    live = replay(
        pipes["EEG-VID"],
        live_raw,
        align="markers",
        trial_windows=4,
        chunk_size=10,
        player_process=True,
    )
    ref = offline_reference(live.decoder, live.windows)
    out["live_EEG-VID"] = live.summary() | {
        "n_windows_expected": 4 * n_live,
        "online_vs_offline_causal_max_abs_proba_diff": float(
            np.abs(np.array([d.proba for d in live.windows]) - ref).max()
        ),
    }
    print("live", json.dumps(out["live_EEG-VID"], default=float), flush=True)
    return out


def _markdown(res: dict) -> str:
    m, b = res["models"], res["budget"]
    lines = [
        "# Online decoding: latency and online vs offline accuracy",
        "",
        f"Data: {res['data']} ({res['n_train']} training trials, {res['n_test']} replayed).",
        f"Command: `{res['command']}`; {res['machine']}.",
        "",
        f"Both models trained as deployed (`make_preprocessing(sfreq, causal=True)`), with the "
        f"same budget `{b['name']}`: up to {b['max_epochs']} epochs, early stopping with "
        f"patience {b['patience']} on a validation split, lr {b['lr']:g}, no Stage 1. "
        + "; ".join(
            f"{name}: {r['n_epochs']} epochs run (weights of epoch {r['selected_epoch']}), "
            f"{r['fit_s']:.0f} s"
            for name, r in m.items()
        )
        + ".",
        "",
        "## Per-window latency, 1 torch thread (ms; last sample received -> decision)",
        "",
        "| model | online median | online p95 | offline predict_proba on one 1-s window "
        "(causal preprocessing) median |",
        "|---|---|---|---|",
    ]
    for name, r in m.items():
        lat, off = r["online_latency"], r["offline_predict_proba_1s_window_with_preprocessing"]
        lines.append(
            f"| {name} (skeegvid.online, causal preprocessing incl.) | "
            f"{lat['median_ms']:.2f} | {lat['p95_ms']:.2f} | {off['median_ms']:.2f} |"
        )
    bd = res["braindecode_EEGClassifier_EEGNet_predict_proba_1_window"]
    lines += [
        f"| braindecode EEGClassifier(EEGNet), predict_proba on one preprocessed window "
        f"(no preprocessing) | {bd['median_ms']:.2f} | {bd['p95_ms']:.2f} | |",
        "",
        "## Replay of the evaluation session (pushed in-process, as fast as it goes)",
        "",
        "| model | offline window acc | online window acc | offline trial acc | online trial "
        "acc | max |online - offline causal| proba | real-time factor |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, r in m.items():
        lines.append(
            f"| {name} | {100 * r['offline_window_accuracy']:.1f}% | "
            f"{100 * r['online_window_accuracy']:.1f}% | {100 * r['offline_trial_accuracy']:.1f}% "
            f"| {100 * r['online_trial_accuracy']:.1f}% | "
            f"{r['online_vs_offline_causal_max_abs_proba_diff']:.1e} | "
            f"{r['realtime_factor']:.0f}x |"
        )
    live = res["live_EEG-VID"]
    lines += [
        "",
        "Offline = the model's own causal pipeline on each 04E epoch, filtered from a fresh "
        "state; online = the same chain run over the continuous replay (trials end to end, "
        "1 s of zeros between them), so a trial starts from the state the previous one left: "
        "that is the only difference between the two. The online decisions equal an offline "
        "run of the chain over the same replay to the printed difference (float32 rounding). "
        "Chance: 50 %.",
        "",
        "## Live replay through PlayerLSL on localhost (EEG-VID, player in a child process)",
        "",
        f"{live['n_windows']} of {live['n_windows_expected']} windows decided over "
        f"{live['duration_s']:.0f} s of stream; latency median {live['latency']['median_ms']:.2f}"
        f" ms, p95 {live['latency']['p95_ms']:.2f} ms; the decoder used "
        f"{live['compute_s']:.2f} s of CPU time for {live['duration_s']:.0f} s of data "
        f"(real-time factor {live['realtime_factor']:.0f}x); samples dropped: "
        f"{live['n_dropped']}; max |online - offline causal| "
        f"{live['online_vs_offline_causal_max_abs_proba_diff']:.1e}. The LSL lag "
        f"(median {live['lag']['median_ms']:.0f} ms) is negative because PlayerLSL stamps each "
        "chunk's last sample one chunk ahead of the time it pushes it.",
        "",
    ]
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--subject", type=int, default=1)
    p.add_argument(
        "--budget",
        default="cpu",
        choices=("quick", "cpu", "paper"),
        help="training budget of both models (skeegvid.evaluation.grid.BUDGETS)",
    )
    p.add_argument("--max-epochs", type=int, help="override the budget's epoch cap (both models)")
    p.add_argument("--live-trials", type=int, default=12, help="trials replayed through LSL")
    p.add_argument("--smoke", action="store_true")
    p.add_argument("--out", default=str(Path(__file__).resolve().parent / "results"))
    args = p.parse_args(argv)
    res = run(args)
    load = os.getloadavg() if hasattr(os, "getloadavg") else None
    res["command"] = "python benchmarks/" + " ".join(
        [Path(sys.argv[0]).name, *(argv or sys.argv[1:])]
    )
    res["machine"] = (
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, load average "
        f"{load[0]:.2f} at the end, torch {torch.__version__}, "
        "1 thread"
    )
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    stem = "online_latency_smoke" if args.smoke else "online_latency"
    (out / f"{stem}.json").write_text(json.dumps(res, indent=2, default=float))
    (out / f"{stem}.md").write_text(_markdown(res))
    print(_markdown(res))
    return 0


if __name__ == "__main__":
    sys.exit(main())
