"""Online decoding: per-window latency, and online vs offline accuracy on a replayed session.

Per-window latency is measured from the moment the decoder receives the chunk
that completes a window (its last sample) to the decision, causal
preprocessing included, at 1 torch thread, for EEG-VID and EEGNet, beside
braindecode's ``EEGClassifier(EEGNet)`` deciding the same preprocessed windows
(its ``predict_proba`` on one window, no preprocessing: its own best case) and
skeegvid's offline ``predict_proba`` on one 1-s window (zero-phase
preprocessing included), all in the same run.

Accuracy: models trained on BCI IV-2b sessions 01T-03T of one subject
(offline, zero-phase preprocessing), then session 04E replayed:

- offline: ``score_windows`` / ``score`` on the 04E epochs (zero phase);
- online: 04E laid end to end (1 s of zeros between trials) and pushed through
  :class:`skeegvid.online.OnlineDecoder` chunk by chunk (causal preprocessing,
  windows from each trial's marker), as fast as it goes: the real-time factor;
- live: the first trials played through ``mne_lsl.player.PlayerLSL`` on
  localhost (player in a child process) and decoded from the LSL stream.

Without the 2b data the same runs on simulated trials. Writes
``online_latency.json`` and ``online_latency.md``::

    python benchmarks/online_latency.py                 # 2b subject 1 if present
    python benchmarks/online_latency.py --smoke         # seconds, simulated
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


def _fit(name: str, sfreq: float, X, y, epochs: int):
    from skeegvid import EEGVIDClassifier, make_pipeline, make_preprocessing

    module = "eegvid" if name == "EEG-VID" else "EEGNetv4"
    clf = EEGVIDClassifier(
        module,
        sfreq=sfreq,
        max_epochs=epochs,
        patience=10,
        lr=1e-3,
        pretrain=False,
        verbose=0,
        random_state=0,
    )
    pipe = make_pipeline(make_preprocessing(sfreq), clf)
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
    epochs = 2 if args.smoke else args.epochs
    raw = trials_to_raw(X[test], y[test], sfreq, ch_names=["C3", "Cz", "C4"], gap=1.0)
    out = {"data": what, "n_train": int(train.sum()), "n_test": int(test.sum()), "models": {}}
    pipes = {}
    for name in ("EEG-VID", "EEGNet"):
        pipe, fit_s = _fit(name, sfreq, X[train], y[train], epochs)
        pipes[name] = pipe
        res = replay(pipe, raw, realtime=False, align="markers", trial_windows=4, chunk_size=10)
        ref = offline_reference(res.decoder, res.windows)
        online = np.array([d.proba for d in res.windows])
        trial = X[test][:1, :, :L]
        out["models"][name] = {
            "fit_s": fit_s,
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
    # braindecode's EEGClassifier on the same (zero-phase preprocessed) windows
    pp = pipes["EEGNet"][:-1]
    Xw = pp.transform(X[train])
    n_win = Xw.shape[2] // L
    Xw = Xw[:, :, : n_win * L].reshape(len(Xw), 3, n_win, L).transpose(0, 2, 1, 3).reshape(-1, 3, L)
    bd = _braindecode(Xw, np.repeat(y[train], n_win), sfreq, epochs)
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
    m = res["models"]
    lines = [
        "# Online decoding: latency and online vs offline accuracy",
        "",
        f"Data: {res['data']} ({res['n_train']} training trials, {res['n_test']} replayed).",
        f"Command: `{res['command']}`; {res['machine']}.",
        "",
        "## Per-window latency, 1 torch thread (ms; last sample received -> decision)",
        "",
        "| model | online median | online p95 | offline predict_proba on one 1-s window "
        "(zero-phase preprocessing) median |",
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
        "Offline = the zero-phase pipeline on the epochs; online = causal preprocessing on the "
        "continuous replay (the model was trained on zero-phase data: the gap is the price of "
        "causality). The online decisions equal an offline run with the same causal filter "
        "to the printed difference (float32 rounding).",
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
    p.add_argument("--epochs", type=int, default=8, help="training epochs of each model")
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
        f"{load[0]:.2f} at the end (other benchmarks running), torch {torch.__version__}, "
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
