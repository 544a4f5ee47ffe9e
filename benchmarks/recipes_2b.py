"""The pooled BCI IV-2b grids of both recipes in one report (issue 33, part 5).

Each recipe's grid has its own folder (``bciciv2b_pooled_cpu``: lr 1e-3 in
both stages, patience 10; ``bciciv2b_pooled_paper``: the study's 3e-4 / 1e-4,
patience 100, up to 10,000 epochs). This reads both results files as one, so
that every arm's rows of the two recipes stand side by side and each claim
gets a verdict per recipe, beside the study's number::

    python benchmarks/recipes_2b.py

Writes ``benchmarks/results/bciciv2b_pooled_recipes/{report.md,gains.png}``
(no results file of its own: the rows stay in their grids' folders).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
RESULTS = Path("benchmarks") / "results"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--grids",
        nargs="+",
        type=Path,
        default=[RESULTS / "bciciv2b_pooled_cpu", RESULTS / "bciciv2b_pooled_paper"],
        help="the benchmark output folders to read (default: the cpu and paper grids)",
    )
    parser.add_argument("--out", type=Path, default=RESULTS / "bciciv2b_pooled_recipes")
    args = parser.parse_args()
    from skeegvid.evaluation.report import make_report

    print(make_report([grid / "results.csv" for grid in args.grids], args.out))


if __name__ == "__main__":
    main()
