"""Peak memory of Stage 1 on 100,000 one-second windows vs the size of the data.

Simulates ``--n-trials`` trials (default 25,000) of ``--n-windows`` (4)
one-second windows, 4 channels x 256 samples (the Muse montage at 256 Hz),
i.e. 100,000 windows, and fits ``TLPPretrainer("EEGNetv4", max_epochs=1)``
on them. Windows should be views or batches, not copies per context: the
peak resident memory above the baseline should stay a small multiple of the
data size (one copy of the data as the window bank is expected: the trials
are validated as float32 and cut once into a contiguous bank).

The peak is the larger of ``resource.getrusage().ru_maxrss`` and psutil's
RSS polled every 20 ms (when psutil is installed); the baseline is the RSS
after importing torch/braindecode and a tiny warm-up fit, before simulating
the data.

Usage::

    python benchmarks/memory.py             # 100,000 windows (about a minute per epoch)
    python benchmarks/memory.py --smoke     # 2,000 windows

Writes ``benchmarks/results/memory.json`` and ``memory.md``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import sys
import threading
import time
import warnings
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def _rss() -> int:
    try:
        import psutil

        return int(psutil.Process().memory_info().rss)
    except ImportError:  # pragma: no cover
        return _maxrss()


def _maxrss() -> int:
    return int(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss) * 1024  # KiB on Linux


class PeakRSS:
    """Poll the RSS in a thread; ``peak`` is the largest value seen."""

    def __init__(self, interval: float = 0.02):
        self.interval = interval
        self.peak = _rss()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self):
        while not self._stop.is_set():
            self.peak = max(self.peak, _rss())
            time.sleep(self.interval)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()
        self.peak = max(self.peak, _rss(), _maxrss())


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n-trials", type=int, default=25_000)
    parser.add_argument("--n-windows", type=int, default=4)
    parser.add_argument("--n-chans", type=int, default=4)
    parser.add_argument("--window-size", type=int, default=256)
    parser.add_argument("--dtype", default="float32", choices=["float32", "float64"])
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--smoke", action="store_true", help="500 trials (seconds)")
    parser.add_argument("--out", default=str(HERE / "results"))
    args = parser.parse_args(argv)
    if args.smoke:
        args.n_trials = 500
    warnings.filterwarnings("ignore")

    import braindecode  # noqa: F401 - imported before the baseline is taken
    import torch

    from skeegvid import TLPPretrainer

    # A tiny fit first, so that lazily imported modules are in the baseline.
    rng = np.random.default_rng(0)
    TLPPretrainer(
        "EEGNetv4", window_size=args.window_size, max_epochs=1, verbose=0, random_state=0
    ).fit(rng.standard_normal((8, args.n_chans, 2 * args.window_size)), np.arange(8) % 2)
    baseline = _rss()
    n_times = args.n_windows * args.window_size
    X = rng.standard_normal((args.n_trials, args.n_chans, n_times), dtype=np.float32)
    X = X.astype(args.dtype, copy=False)
    y = rng.integers(0, 2, args.n_trials)
    data_bytes = X.nbytes
    after_data = _rss()

    pre = TLPPretrainer(
        "EEGNetv4",
        window_size=args.window_size,
        sfreq=float(args.window_size),
        max_epochs=1,
        device=args.device,
        random_state=0,
        verbose=0,
    )
    start = time.perf_counter()
    with PeakRSS() as peak:
        pre.fit(X, y)
    fit_time = time.perf_counter() - start

    n_windows = args.n_trials * args.n_windows
    result = {
        "command": " ".join(["python", "benchmarks/memory.py", *sys.argv[1:]]),
        "machine": {
            "platform": platform.platform(),
            "cpu_count": os.cpu_count(),
            "torch": torch.__version__,
        },
        "n_trials": args.n_trials,
        "n_windows": n_windows,
        "n_chans": args.n_chans,
        "window_size": args.window_size,
        "dtype": args.dtype,
        "data_mb": data_bytes / 2**20,
        "baseline_rss_mb": baseline / 2**20,
        "rss_after_data_mb": after_data / 2**20,
        "peak_rss_mb": peak.peak / 2**20,
        "peak_above_baseline_mb": (peak.peak - baseline) / 2**20,
        "peak_above_baseline_over_data": (peak.peak - baseline) / data_bytes,
        "fit_above_data_over_data": (peak.peak - after_data) / data_bytes,
        "fit_time_s": fit_time,
        "epochs": len(pre.history_),
    }
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    suffix = "_smoke" if args.smoke else ""
    (out / f"memory{suffix}.json").write_text(json.dumps(result, indent=1))
    lines = [
        "# Stage 1 peak memory vs data size",
        "",
        f"Command: `{result['command']}`  ",
        f"Machine: {result['machine']}",
        "",
        "| quantity | value |",
        "|---|---|",
        f"| windows | {n_windows:,} ({args.n_trials:,} trials x {args.n_windows}; "
        f"{args.n_chans} ch x {args.window_size}, {args.dtype}) |",
        f"| data size | {result['data_mb']:.1f} MiB |",
        f"| baseline RSS (imports) | {result['baseline_rss_mb']:.1f} MiB |",
        f"| peak RSS during fit | {result['peak_rss_mb']:.1f} MiB |",
        f"| (peak - baseline) / data | {result['peak_above_baseline_over_data']:.2f} |",
        f"| (peak - RSS with data) / data | {result['fit_above_data_over_data']:.2f} |",
        f"| fit time (1 epoch) | {fit_time:.1f} s |",
    ]
    (out / f"memory{suffix}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
