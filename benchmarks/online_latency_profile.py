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


def _cpu_loops(fns: dict, n: int) -> dict:
    """Median CPU ms of each function, run round-robin (they share the machine's state)."""
    for fn in fns.values():
        for _ in range(10):
            fn()
    ts = {name: [] for name in fns}
    for _ in range(n):
        for name, fn in fns.items():
            t0 = time.thread_time()
            fn()
            ts[name].append(time.thread_time() - t0)
    return {name: float(np.median(v) * 1e3) for name, v in ts.items()}


def _variants(module) -> dict:
    """Eager inference copies of the EEG-VID step: the old one, and the fused one if present."""
    from skeegvid.online.accel import inference_copy
    from skeegvid.online.model import _TLPStep

    try:
        import skeegvid.online.fused  # noqa: F401
    except ImportError:  # the code before this work
        return {"before": _TLPStep(inference_copy(module))}
    return {
        "before": _TLPStep(inference_copy(module, fuse=False)),
        "after": _TLPStep(inference_copy(module)),
    }


def _profile(decoder, n: int) -> dict:
    """CPU ms of each part of one EEG-VID decision (traced, tight round-robin loops)."""
    import torch

    from skeegvid.online.accel import trace_step

    model = decoder.model
    window = _stream(1.0, seed=3)[:, : model.window_size]
    x = torch.from_numpy(model.prepare(window))
    prev, first = model.cache.previous(model.latent_dim)
    chunk = _stream(1.0, seed=4)[:, :CHUNK]
    pre = decoder.preprocessor
    fns = {"causal preprocessing of one 10-sample chunk": lambda: pre.process(chunk)}
    with torch.inference_mode():
        for which, step in _variants(model.decoder.module_).items():
            hist = torch.cat([prev, step.encoder(x)[:, None]], dim=1)
            c, _ = step.intent(hist)
            for name, mod, args in (
                ("encoder", step.encoder, (x,)),
                ("intent", step.intent, (hist,)),
                ("predictor", step.predictor, (hist, c)),
                ("classifier", step.classifier, (torch.cat([hist[:, -1], c, c], 1),)),
                ("whole network step", step, (x, prev, first)),
            ):
                traced = trace_step(mod, args)
                fns[f"{name} [{which}]"] = lambda m=traced, a=args: m(*a)
        return _cpu_loops(fns, n)


def worker(models: Path, seconds: float, block: float, profile_n: int) -> dict:
    import torch

    import skeegvid
    from skeegvid.online import OnlineDecoder, offline_reference
    from skeegvid.online.accel import trace_step
    from skeegvid.persistence import load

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
    variants = _variants(decoders["EEG-VID"].model.decoder.module_)
    if "after" in variants:  # the old network step, in this process, on the same load
        old = OnlineDecoder(pipes["EEG-VID"], sfreq=SFREQ, record=True)
        m = old.model
        example = (
            torch.randn(1, m.n_chans, m.window_size),
            torch.zeros(1, m.n_history - 1, m.latent_dim),
            torch.zeros(1, 1, 1),
        )
        m._step = trace_step(variants["before"], example)
        decoders = {"EEG-VID, before-path network": old} | decoders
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


def _ratios(after: dict, before: dict) -> dict:
    return {m: after[m] / before[m] for m in ("median_ms", "p95_ms", "cpu_median_ms")}


def summarize(res: dict) -> None:
    """Add, to each repetition, the after/before ratios and the probability differences."""
    for rep in res["reps"]:
        b, a = rep["before"]["paths"], rep["after"]["paths"]
        rep["ratio_after_before"] = {
            "EEG-VID, in one process (before-path network vs after)": _ratios(
                a["EEG-VID"], a["EEG-VID, before-path network"]
            ),
            "EEG-VID, parent-commit process vs this tree's": _ratios(a["EEG-VID"], b["EEG-VID"]),
            "EEGNet, parent-commit process vs this tree's": _ratios(a["EEGNet"], b["EEGNet"]),
        }
        p = a["EEG-VID"]["proba"]
        rep["max_abs_proba_diff"] = {
            "cached vs uncached (cache=False)": _max_diff(p, a["EEG-VID uncached, eager"]["proba"]),
            "cached traced vs cached eager": _max_diff(p, a["EEG-VID cached, eager"]["proba"]),
            "cached vs offline predict on the causal-filtered stream": _max_diff(
                p, rep["after"]["offline_causal_proba"]
            ),
            "after vs before-path network": _max_diff(
                p, a["EEG-VID, before-path network"]["proba"]
            ),
            "after vs the parent commit": _max_diff(p, b["EEG-VID"]["proba"]),
        }


def _markdown(res: dict) -> str:
    lines = [
        "# Online per-window latency: before and after (issue 35)",
        "",
        f"Command: `{res['command']}` (under `nice -n 10`); {res['machine']}. Models fitted in "
        "seconds on synthetic trials (latency does not depend on accuracy) with the 2b geometry: "
        "3 channels, 250 Hz, 1-s windows, K = 4, behind `make_preprocessing`; a stream pushed in "
        "chunks of 10 samples, windows back to back, causal preprocessing included, 1 torch "
        f"thread. before = commit `{res['before_commit']}` (its own process), and its network "
        "step (no fused rewrites) run beside the new one in this tree's process; both decode "
        "the same saved models, round-robin in blocks of windows.",
        "",
        "Wall = last sample received -> decision (it includes waiting for a CPU on this shared "
        "machine, heavily: compare the CPU column and the ratios); CPU = `thread_time` of the "
        "push that made the decision.",
        "",
        "| rep | load avg | process | path | n | wall median | wall p95 | CPU median | CPU p95 |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for i, rep in enumerate(res["reps"]):
        load = f"{rep['load_average_start']:.1f}-{rep['load_average_end']:.1f}"
        for which, label in (("before", "parent commit"), ("after", "this tree")):
            for path, r in rep[which]["paths"].items():
                lines.append(
                    f"| {i} | {load} | {label} | {path} | {r['n']} | {r['median_ms']:.2f} | "
                    f"{r['p95_ms']:.2f} | {r['cpu_median_ms']:.2f} | {r['cpu_p95_ms']:.2f} |"
                )
    lines += [
        "",
        "## after / before, same repetition",
        "",
        "| rep | comparison | wall median | wall p95 | CPU median |",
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
        "## Where an EEG-VID decision's time goes",
        "",
        "CPU ms per call, traced parts in tight round-robin loops in this tree's process "
        "(median of each repetition).",
        "",
        "| part | before | after | after / before |",
        "|---|---|---|---|",
    ]
    profs = [rep["after"]["profile_cpu_ms"] for rep in res["reps"]]
    parts = [k[: -len(" [after]")] for k in profs[0] if k.endswith(" [after]")]
    pre = "causal preprocessing of one 10-sample chunk"
    same = ", ".join(f"{p[pre]:.3f}" for p in profs)
    lines.append(f"| {pre} (unchanged) | {same} | {same} | |")
    for part in parts:
        before = [p[f"{part} [before]"] for p in profs]
        after = [p[f"{part} [after]"] for p in profs]
        lines.append(
            f"| {part} | {', '.join(f'{v:.3f}' for v in before)} | "
            f"{', '.join(f'{v:.3f}' for v in after)} | "
            f"{', '.join(f'{x / y:.2f}' for x, y in zip(after, before))} |"
        )
    lines += ["", "## Same probabilities", "", "| comparison | max abs difference (each rep) |"]
    lines.append("|---|---|")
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
