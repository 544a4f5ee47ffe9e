"""The quick pooled BCI IV-2b benchmark: a thin wrapper over ``skeegvid benchmark``.

Equivalent to::

    skeegvid benchmark --dataset bciciv2b --protocol pooled --budget quick \
        --out benchmarks/results/bciciv2b_pooled_quick

Any flag of ``skeegvid benchmark`` may be added (they override these
defaults), e.g. ``--models eegnet,tsrl --seeds 0``. ``--smoke`` runs the
anchors plus EEGNet for one epoch on subjects 1-2 into the temporary folder,
to check that everything starts. Resumable: rerun the same command after an
interruption and finished runs are skipped.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent

DEFAULTS = [
    "--dataset",
    "bciciv2b",
    "--protocol",
    "pooled",
    "--budget",
    "quick",
    "--out",
    str(HERE / "results" / "bciciv2b_pooled_quick"),
]
SMOKE = [
    "--models",
    "eegnet,tsrl,csp-win",
    "--seeds",
    "0",
    "--max-epochs",
    "1",
    "--subjects",
    "1-2",
    "--out",
    str(Path(tempfile.gettempdir()) / "skeegvid-run_2b-smoke"),
]


def main(argv=None) -> int:
    from skeegvid.cli import add_benchmark_parser

    argv = list(sys.argv[1:] if argv is None else argv)
    smoke = "--smoke" in argv
    argv = [a for a in argv if a != "--smoke"]
    parser = argparse.ArgumentParser(prog="run_2b.py")
    add_benchmark_parser(parser.add_subparsers(dest="command", required=True))
    # Later flags win in argparse, so the user's flags override the defaults.
    args = parser.parse_args(["benchmark", *DEFAULTS, *(SMOKE if smoke else []), *argv])
    return args.func(args)


if __name__ == "__main__":
    raise SystemExit(main())
