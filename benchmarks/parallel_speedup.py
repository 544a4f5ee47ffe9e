"""Wall time of one benchmark grid run serially and with ``--n-jobs 2``, in one run.

The grid: EEGNet x {plain, Stage 1} x seeds 0-3 (8 fits) under the pooled
protocol on a small synthetic two-subject dataset (a planted 12 Hz rhythm),
each fit on 1 torch thread. The two runs write to fresh folders; their rows
are compared (they must be equal but for the fit times). Writes
``benchmarks/results/parallel_speedup.{json,md}``.

    python benchmarks/parallel_speedup.py   # on otherwise idle cores
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
from sklearn.utils import Bunch

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from skeegvid._provenance import provenance  # noqa: E402
from skeegvid.evaluation.results import KEY  # noqa: E402
from skeegvid.evaluation.runner import run_benchmark  # noqa: E402

OUT = ROOT / "benchmarks" / "results" / "parallel_speedup"
# Fits long enough (about 15 s each) that the fixed cost of handing a fit to a worker
# does not decide the ratio (at 12 epochs a fit took 3 s, and the ratio measured that cost).
GRID = dict(models="eegnet", pretrain="both", seeds="0-3", max_epochs=60, patience=60, threads=1)
SAME = ["window_accuracy", "trial_accuracy", "stage1_epochs", "stage2_epochs"]


def dataset(sfreq: float = 100.0, n_trials: int = 96, seed: int = 0) -> Bunch:
    """2 subjects x sessions 01T/02E, class = 12 Hz power on channel 0, 2-s trials."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(2 * sfreq)) / sfreq
    X, y, meta = [], [], []
    for subject in (1, 2):
        for session in ("01T", "02E"):
            for i in range(n_trials):
                label = i % 2
                x = rng.standard_normal((3, len(t)))
                x[0] += 2.0 * label * np.sin(2 * np.pi * 12 * t + rng.uniform(0, 6))
                X.append(x)
                y.append(label)
                meta.append({"subject": subject, "session": session, "run": "0"})
    return Bunch(
        X=np.stack(X), y=np.array(y), metadata=pd.DataFrame(meta), name="synth", sfreq=sfreq
    )


def timed(n_jobs: int, folder: Path) -> tuple[float, pd.DataFrame]:
    start = time.perf_counter()
    frame = run_benchmark(dataset(), "pooled", out=folder, verbose=False, n_jobs=n_jobs, **GRID)
    return time.perf_counter() - start, frame


def _import_torch(_):
    import torch

    import skeegvid.evaluation.execution  # noqa: F401
    from skeegvid.nn.registry import resolve_backbone_class

    resolve_backbone_class(
        "EEGNet"
    )  # imports braindecode (about 4 s), as a worker's first fit would
    return torch.get_num_threads()


def _warm(n_jobs: int) -> None:
    """Start the worker pool and import torch there (once per call, not per fit)."""
    from joblib.externals.loky import get_reusable_executor

    pool = get_reusable_executor(max_workers=n_jobs, timeout=300)
    list(pool.map(_import_torch, range(n_jobs)))


def main() -> None:
    walls: dict[int, list[float]] = {1: [], 2: []}
    fits: dict[int, list[float]] = {1: [], 2: []}
    frames = {}
    with tempfile.TemporaryDirectory() as tmp:
        _warm(2)
        # alternate the two, twice, so that a change of the other sessions' load hits both
        for repeat in range(2):
            for n_jobs in (1, 2):
                wall, frame = timed(n_jobs, Path(tmp) / f"{n_jobs}-{repeat}")
                walls[n_jobs].append(wall)
                fits[n_jobs].append(float(frame[frame.subject == "all"]["fit_time"].sum()))
                frames[n_jobs] = frame
    serial_s, parallel_s = sum(walls[1]), sum(walls[2])
    # the fits' own time over the wall time: about 1 serially, up to 2 when two overlap
    overlap = {n: sum(fits[n]) / sum(walls[n]) for n in walls}
    cols = [*KEY, "subject", *SAME]
    same = (
        frames[1]
        .sort_values(cols)[cols]
        .reset_index(drop=True)
        .equals(frames[2].sort_values(cols)[cols].reset_index(drop=True))
    )
    n_fits = len(frames[1][frames[1].subject == "all"])
    prov = provenance(1)
    load = os.getloadavg()
    result = {
        "grid": dict(GRID),
        "n_fits": n_fits,
        "serial_s": round(serial_s, 1),
        "n_jobs_2_s": round(parallel_s, 1),
        "ratio": round(parallel_s / serial_s, 3),
        "serial_runs_s": [round(v, 1) for v in walls[1]],
        "n_jobs_2_runs_s": [round(v, 1) for v in walls[2]],
        "fit_time_over_wall": {str(n): round(v, 2) for n, v in overlap.items()},
        "same_rows": bool(same),
        "load_average_at_end": load,
        "note": "the machine's 2 cores were shared with other sessions during the run",
        **prov,
    }
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.with_suffix(".json").write_text(json.dumps(result, indent=1) + "\n")
    OUT.with_suffix(".md").write_text(
        "# `--n-jobs 2` against serial, one grid, one run\n\n"
        f"Grid: {n_fits} fits (EEGNet x plain/Stage 1 x seeds 0-3, pooled, synthetic 2-subject "
        f"data, 96 trials per session, max_epochs {GRID['max_epochs']}, 1 torch thread per "
        f"fit), written by `python benchmarks/parallel_speedup.py` (at nice {os.nice(0)}). "
        "Each is run "
        "twice, alternating (serial, `--n-jobs 2`, serial, `--n-jobs 2`), after the worker "
        "pool has started and imported braindecode; the times are the sums of both.\n\n"
        "| run | wall time (s) | fits' own time / wall time |\n|---|---|---|\n"
        f"| serial | {serial_s:.1f} | {overlap[1]:.2f} |\n"
        f"| `--n-jobs 2` | {parallel_s:.1f} | {overlap[2]:.2f} |\n\n"
        f"Ratio `--n-jobs 2` / serial: **{parallel_s / serial_s:.2f}** (goal: at most 0.6 on 2 "
        f"cores). Same rows: {same}. {prov['machine']['cpu_count']} cores, **shared with other "
        f"sessions** during the run (load average at its end: "
        f"{', '.join(f'{v:.1f}' for v in load)}): their load changed during the runs, so the "
        "ratio is noisy. The fits' own time over the wall time shows how far the fits "
        "overlapped (1 serially, up to 2 with two workers), whatever CPU share they got; "
        "niced, they get only the cycles other processes leave, so on cores those keep busy "
        "two workers cannot run faster than one.\n"
    )
    print(json.dumps({k: result[k] for k in ("serial_s", "n_jobs_2_s", "ratio", "same_rows")}))
    print(json.dumps(result["fit_time_over_wall"]))


if __name__ == "__main__":
    main()
