"""Copy finished runs from one benchmark folder's results.csv into another's.

Two grids can hold the same runs: leave-one-subject-out plain and train-only
TLP are cells of both issue 12's table (``bciciv2b_loso_cpu``) and issue 13's
(``bciciv2b_loso_cpu_unlabeled``, where the report pairs them with the
transductive arm). Copying them, instead of fitting them twice, lets the
runner skip them on resume (it skips every run whose key is in the file).
Only the arms both grids hold are copied: the plain backbone, its
compute-matched run, and TLP with the study's Stage 1 (λ_cls 0.1, RoPE, every
term), all with Stage 1 on the training trials and every label kept. The
ablations and the unlabelled-EEG arms stay in their own grid.

    python benchmarks/share_runs.py SOURCE_FOLDER DESTINATION_FOLDER

Prints how many runs were copied; a run already in the destination is left
as it is.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from skeegvid.evaluation.results import (  # noqa: E402
    KEY,
    _append,
    _done_keys,
    read_results,
    select_rows,
)

#: The study's setting, the one the two grids share.
SHARED = {"stage1_data": "train", "label_fraction": "1"}
#: The arms both grids hold: plain, compute-matched plain, TLP as the study runs it.
ARMS = [
    {"pretrain": "no"},
    {"pretrain": "matched"},
    {"pretrain": "yes", "objective": "full", "lambda_cls": "0.1", "predictor": "rope"},
]


def share_runs(source: Path, destination: Path) -> int:
    """Append to ``destination/results.csv`` the shared runs of ``source`` it lacks.

    Returns the number of runs (a run is every row with one :data:`KEY`) copied.
    """
    runs = read_results(source / "results.csv")
    rows = pd.concat([select_rows(runs, **SHARED, **arm) for arm in ARMS])
    target = destination / "results.csv"
    done = _done_keys(read_results(target))
    keys = [tuple(str(v) for v in row) for row in rows[KEY].itertuples(index=False)]
    new = rows[[key not in done for key in keys]]
    if not new.empty:
        destination.mkdir(parents=True, exist_ok=True)
        _append(target, new)
    return len(_done_keys(new))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("source", type=Path)
    parser.add_argument("destination", type=Path)
    args = parser.parse_args(argv)
    copied = share_runs(args.source, args.destination)
    print(f"share_runs: {copied} run(s) copied from {args.source} to {args.destination}")


if __name__ == "__main__":
    main()
