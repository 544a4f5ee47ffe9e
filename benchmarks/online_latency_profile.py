"""Online per-window latency of EEG-VID and EEGNet, before and after the latency work (issue 35).

Latency does not depend on accuracy, so the models are fitted in seconds on
synthetic trials (1 epoch) with the real BCI IV-2b geometry: 3 channels,
250 Hz, 1-s windows, K = 4 windows per EEG-VID history, behind
``make_preprocessing`` (its causal counterpart runs online). A synthetic
stream is pushed to :class:`skeegvid.online.OnlineDecoder` in chunks of 10
samples (windows back to back, one history over the stream); each window's
latency runs from receiving the chunk that completes it to its decision,
causal preprocessing included, on ONE torch thread.

"before" is the code of ``--before`` (default: the commit this work started
from), exported with ``git archive`` into a temporary folder; "after" is this
tree. Both decode the SAME saved models, each in its own worker process, one
after the other in every repetition, so that they share the machine's load.
Each worker also runs, round-robin in blocks of windows, the other paths:
EEG-VID uncached (``cache=False``: the whole K-window history re-encoded per
decision, as offline) and cached but eager (``accelerate=False``), and EEGNet.

Per window it reports the wall-clock latency (median, p95) and the CPU time
of the push that made the decision (``time.thread_time``: robust to the
other processes of a loaded machine), the load average, the after/before
ratios of the same repetition, a profile of where an EEG-VID decision's time
goes (CPU time of each part, run in a tight loop), and the largest
difference between the cached, uncached and offline-causal probabilities::

    python benchmarks/online_latency_profile.py             # 3 repetitions
    python benchmarks/online_latency_profile.py --reps 1 --seconds 20   # quick
"""

from __future__ import annotations

import argparse
import io
import json
import os
import platform
import subprocess
import sys
import tarfile
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SFREQ, N_CHANS, CHUNK = 250.0, 3, 10
#: The code before the latency work of issue 35.
BEFORE = "e9318d8"


def _fit_and_save(folder: Path) -> dict:
    import torch

    sys.path.insert(0, str(ROOT / "tests"))
    from _data import planted_trials

    from skeegvid import EEGVIDClassifier, make_pipeline, make_preprocessing
    from skeegvid.persistence import save

    torch.set_num_threads(1)
    X, y = planted_trials(16, N_CHANS, 4, int(SFREQ), strength=0.5, seed=0)
    X = X.astype(np.float64) * 1e-5  # volts, as the 2b files
    fit_s = {}
    for name, module in (("EEG-VID", "eegvid"), ("EEGNet", "EEGNetv4")):
        clf = EEGVIDClassifier(
            module, sfreq=SFREQ, max_epochs=1, pretrain=False, verbose=0, random_state=0
        )
        pipe = make_pipeline(make_preprocessing(SFREQ), clf)
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            pipe.fit(X, y)
        fit_s[name] = time.perf_counter() - t0
        save(pipe, folder / f"{name}.skeegvid")
    return fit_s


def _export(ref: str, folder: Path) -> str:
    """The ``skeegvid`` package of commit ``ref``, extracted under ``folder``."""
    commit = subprocess.run(
        ["git", "-C", str(ROOT), "rev-parse", "--short", ref],
        check=True,
        capture_output=True,
        text=True,
    ).stdout.strip()
    blob = subprocess.run(
        ["git", "-C", str(ROOT), "archive", commit, "skeegvid"], check=True, capture_output=True
    ).stdout
    with tarfile.open(fileobj=io.BytesIO(blob)) as tar:
        tar.extractall(folder, filter="data")
    return commit


# -- the worker: one code version, every path, in one process -------------------------------
def _stream(seconds: float, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    n = int(seconds * SFREQ)
    t = np.arange(n) / SFREQ
    x = rng.standard_normal((N_CHANS, n)) + np.sin(2 * np.pi * 11 * t)
    return (x * 1e-5 + 2e-5).astype(np.float64)


def _push_all(decoder, x: np.ndarray, cpu: list) -> None:
    for pos in range(0, x.shape[1], CHUNK):
        t0 = time.thread_time()
        out = decoder.push(x[:, pos : pos + CHUNK])
        if out:
            cpu.append(time.thread_time() - t0)


def _cpu_loop(fn, n: int) -> float:
    for _ in range(10):
        fn()
    ts = []
    for _ in range(n):
        t0 = time.thread_time()
        fn()
        ts.append(time.thread_time() - t0)
    return float(np.median(ts) * 1e3)


def _profile(decoder, n: int) -> dict:
    """CPU ms of each part of one EEG-VID decision (tight loops, traced parts)."""
    import torch

    from skeegvid.online.accel import trace_step

    model = decoder.model
    net = model._step
    window = _stream(1.0, seed=3)[:, : model.window_size]
    x = torch.from_numpy(model.prepare(window))
    prev, first = model.cache.previous(model.latent_dim)
    from skeegvid.online.model import _build_step

    eager = _build_step(model.decoder.module_, "tlp", True)
    hist = torch.cat([prev, eager.encoder(x)[:, None]], dim=1)
    c, _ = eager.intent(hist)
    parts = {
        "encoder": (eager.encoder, (x,)),
        "intent": (eager.intent, (hist,)),
        "predictor": (eager.predictor, (hist, c)),
    }
    chunk = _stream(1.0, seed=4)[:, :CHUNK]
    pre = decoder.preprocessor
    out = {"causal preprocessing of one 10-sample chunk": _cpu_loop(lambda: pre.process(chunk), n)}
    with torch.inference_mode():
        for name, (mod, args) in parts.items():
            traced = trace_step(mod, args)
            out[f"{name} (traced)"] = _cpu_loop(lambda m=traced, a=args: m(*a), n)
        out["whole network step (traced)"] = _cpu_loop(lambda: net(x, prev, first), n)
    out["IncrementalModel.step (network + input scaling + cache)"] = _cpu_loop(
        lambda: model.step(window), n
    )
    return out


def worker(models: Path, seconds: float, block: float, profile_n: int) -> dict:
    import torch

    import skeegvid
    from skeegvid.persistence import load
    from skeegvid.online import OnlineDecoder, offline_reference

    torch.set_num_threads(1)
    pipes = {name: load(models / f"{name}.skeegvid") for name in ("EEG-VID", "EEGNet")}
    paths = {
        "EEG-VID": (pipes["EEG-VID"], {}),
        "EEG-VID cached, eager": (pipes["EEG-VID"], {"accelerate": False}),
        "EEG-VID uncached, eager": (pipes["EEG-VID"], {"cache": False, "accelerate": False}),
        "EEGNet": (pipes["EEGNet"], {}),
    }
    decoders = {
        name: OnlineDecoder(pipe, sfreq=SFREQ, record=True, **kw)
        for name, (pipe, kw) in paths.items()
    }
    x = _stream(seconds)
    cpu = {name: [] for name in decoders}
    n_block = int(block * SFREQ)
    for pos in range(0, x.shape[1], n_block):  # round-robin: every path sees the same load
        for name, dec in decoders.items():
            _push_all(dec, x[:, pos : pos + n_block], cpu[name])
    out = {"skeegvid": skeegvid.__file__, "paths": {}}
    for name, dec in decoders.items():
        wins = [d for d in dec.history if d.kind == "window"]
        lat = np.array([d.latency for d in wins]) * 1e3
        c = np.array(cpu[name]) * 1e3
        out["paths"][name] = {
            "n": int(lat.size),
            "median_ms": float(np.median(lat)),
            "p95_ms": float(np.percentile(lat, 95)),
            "cpu_median_ms": float(np.median(c)),
            "cpu_p95_ms": float(np.percentile(c, 95)),
            "kind": dec.model.kind,
            "accelerated": bool(dec.model.accelerated),
            "proba": np.array([d.proba for d in wins]).tolist(),
        }
    ref = offline_reference(decoders["EEG-VID"], decoders["EEG-VID"].history)
    out["offline_causal_proba"] = ref.tolist()
    out["profile_cpu_ms"] = _profile(decoders["EEG-VID"], profile_n)
    return out


# -- the driver ---------------------------------------------------------------------------
def _run_worker(code_root: Path, models: Path, args) -> dict:
    env = dict(os.environ, OMP_NUM_THREADS="1", MKL_NUM_THREADS="1", PYTHONPATH=str(code_root))
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", str(models)]
    cmd += ["--seconds", str(args.seconds), "--block", str(args.block)]
    cmd += ["--profile-n", str(args.profile_n)]
    res = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=str(code_root))
    if res.returncode:
        raise RuntimeError(f"worker failed:\n{res.stderr[-3000:]}")
    return json.loads(res.stdout.strip().splitlines()[-1])


def _max_diff(a, b) -> float:
    return float(np.abs(np.asarray(a) - np.asarray(b)).max())


def run(args) -> dict:
    tmp = Path(tempfile.mkdtemp(prefix="skeegvid-latency-"))
    fit_s = _fit_and_save(tmp)
    before = _export(args.before, tmp / "before")
    codes = {"before": tmp / "before", "after": ROOT}
    reps = []
    for rep in range(args.reps):
        entry = {"load_average_start": os.getloadavg()[0]}
        for which, root in codes.items():
            entry[which] = _run_worker(root, tmp, args)
            print(
                rep,
                which,
                {k: round(v["median_ms"], 2) for k, v in entry[which]["paths"].items()},
                flush=True,
            )
        entry["load_average_end"] = os.getloadavg()[0]
        reps.append(entry)
    return {"before_commit": before, "fit_s": fit_s, "reps": reps}


def summarize(res: dict) -> dict:
    rows = []
    for i, rep in enumerate(res["reps"]):
        for which in ("before", "after"):
            for path, r in rep[which]["paths"].items():
                rows.append(
                    {"rep": i, "code": which, "path": path}
                    | {k: r[k] for k in ("n", "median_ms", "p95_ms", "cpu_median_ms", "cpu_p95_ms")}
                )
        b, a = rep["before"]["paths"], rep["after"]["paths"]
        rep["ratio_after_before"] = {
            path: {m: a[path][m] / b[path][m] for m in ("median_ms", "p95_ms", "cpu_median_ms")}
            for path in ("EEG-VID", "EEGNet")
        }
        p = a["EEG-VID"]["proba"]
        rep["max_abs_proba_diff"] = {
            "after cached vs after uncached": _max_diff(p, a["EEG-VID uncached, eager"]["proba"]),
            "after cached traced vs cached eager": _max_diff(
                p, a["EEG-VID cached, eager"]["proba"]
            ),
            "after cached vs offline causal": _max_diff(p, rep["after"]["offline_causal_proba"]),
            "after vs before (EEG-VID)": _max_diff(p, b["EEG-VID"]["proba"]),
        }
    return {"rows": rows}


def _markdown(res: dict) -> str:
    lines = [
        "# Online per-window latency: before and after (issue 35)",
        "",
        f"Command: `{res['command']}`; {res['machine']}. Models fitted in seconds on synthetic "
        "trials (latency does not depend on accuracy) with the 2b geometry: 3 channels, 250 Hz, "
        "1-s windows, K = 4; pushed in chunks of 10 samples, causal preprocessing included, 1 "
        f"torch thread. before = commit `{res['before_commit']}`, after = this tree; both "
        "decode the same saved models in the same repetition.",
        "",
        "Wall = last sample received -> decision (includes waiting for the CPU on this shared "
        "machine); CPU = `thread_time` of the push that made the decision.",
        "",
        "| rep | load avg | code | path | n | wall median | wall p95 | CPU median | CPU p95 |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for i, rep in enumerate(res["reps"]):
        load = f"{rep['load_average_start']:.1f}-{rep['load_average_end']:.1f}"
        for which in ("before", "after"):
            for path, r in rep[which]["paths"].items():
                lines.append(
                    f"| {i} | {load} | {which} | {path} | {r['n']} | {r['median_ms']:.2f} | "
                    f"{r['p95_ms']:.2f} | {r['cpu_median_ms']:.2f} | {r['cpu_p95_ms']:.2f} |"
                )
    lines += [
        "",
        "## after / before, same repetition",
        "",
        "| rep | path | wall median | wall p95 | CPU median |",
        "|---|---|---|---|---|",
    ]
    for i, rep in enumerate(res["reps"]):
        for path, r in rep["ratio_after_before"].items():
            lines.append(
                f"| {i} | {path} | {r['median_ms']:.2f} | {r['p95_ms']:.2f} | "
                f"{r['cpu_median_ms']:.2f} |"
            )
    lines += [
        "",
        "## Where an EEG-VID decision's time goes (CPU ms, tight loops, rep 0)",
        "",
        "| part | before | after |",
        "|---|---|---|",
    ]
    b, a = (res["reps"][0][w]["profile_cpu_ms"] for w in ("before", "after"))
    for part in a:
        lines.append(f"| {part} | {b.get(part, float('nan')):.3f} | {a[part]:.3f} |")
    lines += [
        "",
        "## Same probabilities",
        "",
        "| comparison | max abs difference (each rep) |",
        "|---|---|",
    ]
    for key in res["reps"][0]["max_abs_proba_diff"]:
        vals = ", ".join(f"{rep['max_abs_proba_diff'][key]:.1e}" for rep in res["reps"])
        lines.append(f"| {key} | {vals} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--reps", type=int, default=3)
    p.add_argument("--seconds", type=float, default=60.0, help="stream decoded per path per rep")
    p.add_argument("--block", type=float, default=10.0, help="seconds per round-robin turn")
    p.add_argument("--profile-n", type=int, default=200, help="iterations of each profiled part")
    p.add_argument("--before", default=BEFORE, help="git ref of the 'before' code")
    p.add_argument("--out", default=str(Path(__file__).resolve().parent / "results"))
    p.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.worker:
        print(json.dumps(worker(Path(args.worker), args.seconds, args.block, args.profile_n)))
        return 0
    sys.path.insert(0, str(ROOT))  # this tree's skeegvid, not an installed one
    import torch

    res = run(args)
    summarize(res)
    for rep in res["reps"]:  # the probabilities served the comparisons; keep the file small
        for which in ("before", "after"):
            rep[which].pop("offline_causal_proba", None)
            for r in rep[which]["paths"].values():
                r.pop("proba", None)
    res["command"] = "python benchmarks/" + " ".join(
        [Path(sys.argv[0]).name, *(argv if argv is not None else sys.argv[1:])]
    )
    res["machine"] = (
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores shared with other "
        f"sessions, torch {torch.__version__}"
    )
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "online_latency_profile.json").write_text(json.dumps(res, indent=1, default=float))
    (out / "online_latency_profile.md").write_text(_markdown(res))
    print(_markdown(res))
    return 0


if __name__ == "__main__":
    sys.exit(main())
