"""The README's demo table, rendered from the committed demo results.

The numbers live in ``benchmarks/results/demo.json``: the ``results.json`` of
one ``skeegvid demo`` run at its defaults (1 torch thread, which makes it
deterministic). This script writes the README's table between its
``<!-- demo-table:start -->`` and ``<!-- demo-table:end -->`` markers;
``tests/test_readme.py`` checks they agree, and a ``slow`` test reruns the demo
and compares it with the committed file.

    # re-measure (about 4-7 min of CPU), commit the numbers, update the README
    skeegvid demo --out /tmp/demo-run
    python benchmarks/demo_table.py --results /tmp/demo-run/results.json --write
    python benchmarks/demo_table.py --check   # exit 1 if the README is stale
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import sys
from pathlib import Path

from skeegvid.demo import readme_table

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "demo.json"
README = ROOT / "README.md"
START, END = "<!-- demo-table:start -->", "<!-- demo-table:end -->"
BLOCK = re.compile(re.escape(START) + r"\n(.*?)\n" + re.escape(END), re.S)


def rendered(results_path: Path = RESULTS) -> str:
    """The table for the README from a results file."""
    return readme_table(json.loads(Path(results_path).read_text()))


def readme_block(readme: Path = README) -> str:
    """The README's text between the markers."""
    match = BLOCK.search(readme.read_text(encoding="utf-8"))
    if match is None:
        raise SystemExit(f"{readme} has no {START} ... {END} block.")
    return match.group(1)


def main(argv=None) -> int:
    """Copy a run's results (``--results``), then write or check the README.

    With ``--check``, ``--results`` is compared with the README, not copied: a
    check changes no file.
    """
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--results", type=Path, help="a demo results.json to commit first (--check: to compare)"
    )
    parser.add_argument("--write", action="store_true", help="rewrite the README's table")
    parser.add_argument("--check", action="store_true", help="exit 1 if the README is stale")
    args = parser.parse_args(argv)
    source = RESULTS
    if args.results is not None and args.check and not args.write:
        source = args.results
    elif args.results is not None:
        shutil.copyfile(args.results, RESULTS)
        print(f"Copied {args.results} to {RESULTS.relative_to(ROOT)}")
    table = rendered(source)
    if args.write:
        text = README.read_text(encoding="utf-8")
        readme_block()  # fails clearly without the markers
        README.write_text(BLOCK.sub(lambda _: f"{START}\n{table}\n{END}", text), encoding="utf-8")
        print(f"Wrote the demo table into {README.relative_to(ROOT)}")
    elif args.check:
        if readme_block() != table:
            print(f"README's demo table differs from {source}:", file=sys.stderr)
            print(table, file=sys.stderr)
            return 1
        print(f"README's demo table matches {source}")
    else:
        print(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
