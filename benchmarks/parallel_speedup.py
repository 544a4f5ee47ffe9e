"""Wall time of one benchmark grid run serially and with ``--n-jobs 2``, in one run.

The grid: EEGNet x {plain, Stage 1} x seeds 0-3 (8 fits) under the pooled
protocol on a small synthetic two-subject dataset (a planted 12 Hz rhythm),
each fit on 1 torch thread. The two runs write to fresh folders; their rows
are compared (they must be equal but for the fit times). Writes
``benchmarks/results/parallel_speedup.{json,md}``.

    nice -n 10 python benchmarks/parallel_speedup.py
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
GRID = dict(models="eegnet", pretrain="both", seeds="0-3", max_epochs=8, patience=8, threads=1)
SAME = ["window_accuracy", "trial_accuracy", "stage1_epochs", "stage2_epochs"]


def dataset(sfreq: float = 100.0, n_trials: int = 48, seed: int = 0) -> Bunch:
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


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        serial_s, serial = timed(1, Path(tmp) / "serial")
        parallel_s, parallel = timed(2, Path(tmp) / "parallel")
    cols = [*KEY, "subject", *SAME]
    same = (
        serial.sort_values(cols)[cols]
        .reset_index(drop=True)
        .equals(parallel.sort_values(cols)[cols].reset_index(drop=True))
    )
    n_fits = len(serial[serial.subject == "all"])
    prov = provenance(1)
    result = {
        "grid": {k: v for k, v in GRID.items()},
        "n_fits": n_fits,
        "serial_s": round(serial_s, 1),
        "n_jobs_2_s": round(parallel_s, 1),
        "ratio": round(parallel_s / serial_s, 3),
        "same_rows": bool(same),
        "load_average_at_end": os.getloadavg(),
        "note": "the machine's 2 cores were shared with other sessions during the run",
        **prov,
    }
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.with_suffix(".json").write_text(json.dumps(result, indent=1) + "\n")
    OUT.with_suffix(".md").write_text(
        "# `--n-jobs 2` against serial, one grid, one run\n\n"
        f"Grid: {n_fits} fits (EEGNet x plain/Stage 1 x seeds 0-3, pooled, synthetic 2-subject "
        "data, max_epochs 8, 1 torch thread per fit), written by "
        "`nice -n 10 python benchmarks/parallel_speedup.py`.\n\n"
        "| run | wall time (s) |\n|---|---|\n"
        f"| serial | {serial_s:.1f} |\n| `--n-jobs 2` | {parallel_s:.1f} |\n\n"
        f"Ratio `--n-jobs 2` / serial: **{parallel_s / serial_s:.2f}** (goal: at most 0.6 on 2 "
        f"cores). Same rows: {same}. {prov['machine']['cpu_count']} cores, **shared with other "
        f"sessions** during the run (load average at its end: "
        f"{', '.join(f'{v:.1f}' for v in os.getloadavg())}): their load changed during the "
        "two runs, so the ratio is noisy.\n"
    )
    print(json.dumps({k: result[k] for k in ("serial_s", "n_jobs_2_s", "ratio", "same_rows")}))


if __name__ == "__main__":
    main()
