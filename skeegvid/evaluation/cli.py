"""The ``skeegvid benchmark`` sub-command: its arguments and what it runs.

Registered by :mod:`skeegvid.cli` with :func:`add_benchmark_parser`; it runs
:func:`~skeegvid.evaluation.runner.run_benchmark` once per protocol, then
:func:`~skeegvid.evaluation.report.make_report`.
"""

from __future__ import annotations

import argparse
import sys

__all__ = ["add_benchmark_parser", "run_benchmark_cli"]

_DESCRIPTION = (
    "Run (or resume) a benchmark grid and write results.csv/json, report.md and gains.png. "
    "Budgets: quick = max_epochs 30, patience 10, lr 3e-4 / 1e-4, seeds 0-2 (a first look on "
    "a 2-core CPU); cpu = max_epochs 150, patience 10, lr 1e-3 in both stages, seeds 0-4 "
    "(converges on a 2-core CPU); paper = the study's policy: max_epochs 10,000, patience "
    "100, lr 3e-4 / 1e-4, seeds 0-4. No budget uses a learning-rate schedule. --pretrain all "
    "adds the compute-matched plain arm (as many epochs as the Stage 1 run's two stages; "
    "under paper with the same patience 100, under quick and cpu with none). Fits run in "
    "--n-jobs worker processes or on a dask cluster (--scheduler); each checkpoints every "
    "epoch under OUT/checkpoints, so a call stopped anywhere resumes, fits included."
)


def add_benchmark_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``benchmark`` sub-command to an ``argparse`` subparsers object.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        What ``ArgumentParser.add_subparsers`` returned.

    Returns
    -------
    argparse.ArgumentParser
        The sub-parser; its default ``func`` is :func:`run_benchmark_cli`.
    """
    from .grid import ARMS, BUDGETS, DEFAULT_MODELS
    from .results import OBJECTIVES

    p = subparsers.add_parser(
        "benchmark",
        help="Run the study's protocols (models x Stage 1 x seeds) and write a report.",
        description=_DESCRIPTION,
    )
    p.add_argument("--dataset", default="bciciv2b", choices=["bciciv2b", "sim"])
    p.add_argument("--data", default=None, help="data folder (default: SKEEGVID_DATA)")
    p.add_argument(
        "--protocol", default="pooled", help="pooled, within, loso, or a comma-separated list"
    )
    p.add_argument(
        "--models",
        default=",".join(DEFAULT_MODELS),
        help=f"comma-separated, from {', '.join(DEFAULT_MODELS)}",
    )
    p.add_argument("--pretrain", default="both", choices=list(ARMS))
    p.add_argument("--seeds", default=None, help="e.g. 0-4 or 0,2 (default: the budget's)")
    p.add_argument("--budget", default="quick", choices=list(BUDGETS))
    p.add_argument("--max-epochs", type=int, default=None, help="override the budget's cap")
    p.add_argument("--patience", type=int, default=None, help="override the budget's patience")
    p.add_argument("--out", default="skeegvid-benchmark", help="output folder")
    p.add_argument("--device", default="cpu", help="cpu or cuda (each fit on its worker's GPU)")
    p.add_argument(
        "--subjects", default=None, help="e.g. 1-9; for loso: the subjects held out in turn"
    )
    p.add_argument("--lambda-cls", default=None, help="Stage 1 weights, e.g. 0,0.1,0.2,0.3")
    p.add_argument("--predictor", default=None, help="e.g. rope,lstm,gru,transformer")
    p.add_argument(
        "--objective",
        default=None,
        help=f"Stage 1 objectives, from {','.join(OBJECTIVES)} (ce = CE-only; default full)",
    )
    p.add_argument(
        "--stage1-data",
        default=None,
        help="what Stage 1 fits on: train (default), train+test (adds the test trials' EEG "
        "without labels: transductive, its own configuration), or both: train,train+test",
    )
    p.add_argument(
        "--label-fraction",
        default=None,
        help="fractions of labelled training trials, e.g. 0.1,0.25,0.5,1 (default 1); the "
        "rest join Stage 1 unlabelled, and plain networks train on the labelled part",
    )
    _add_execution_arguments(p)
    p.set_defaults(func=run_benchmark_cli)
    return p


def _add_execution_arguments(p: argparse.ArgumentParser) -> None:
    """How and where the fits run, and what is printed."""
    p.add_argument(
        "--threads",
        type=int,
        default=1,
        help="torch threads of each fit (default: 1, as demo and online: results are "
        "reproducible at a fixed thread count; use --n-jobs for the other cores)",
    )
    p.add_argument(
        "--n-jobs",
        type=int,
        default=1,
        help="fits at once, each in its own worker process (1: in this process)",
    )
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="run the fits on a running dask.distributed cluster (its scheduler's address, "
        'e.g. tcp://10.0.0.5:8786; pip install "skeegvid[dist]"); OUT must be on a file '
        "system the workers share (checkpoints)",
    )
    p.add_argument(
        "--checkpoint-dir",
        default=None,
        metavar="DIR",
        help="where the fits checkpoint every epoch (default: OUT/checkpoints), e.g. a "
        "folder that outlives this machine; each OUT gets its own subfolder there",
    )
    p.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="an estimator parameter for every run (repeatable), e.g. heads=full; "
        "use a separate --out: it is not part of the run key",
    )
    p.add_argument(
        "--stop-by",
        default=None,
        metavar="TIME",
        help="start no run expected to end after TIME (HH:MM: its next time, tomorrow once "
        "passed, now during that minute; or an ISO date-time); the expected duration is "
        "the median of the arm's latest runs in results.csv",
    )
    p.add_argument("--report-only", action="store_true", help="only rewrite the report")
    p.add_argument(
        "--raise-errors",
        action="store_true",
        help="stop at the first failure, with its traceback",
    )
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar or lines")
    p.add_argument(
        "-v",
        "--verbose",
        action="store_true",
        help="also print each fit's epoch log (both stages); changes no result",
    )


def _parse_params(items) -> dict:
    """``["heads=full", "batch_size=32"]`` -> ``{"heads": "full", "batch_size": 32}``."""
    import ast

    params = {}
    for item in items or []:
        name, sep, value = item.partition("=")
        if not sep or not name:
            raise SystemExit(f"--param expects NAME=VALUE, got {item!r}.")
        try:
            params[name] = ast.literal_eval(value)
        except (ValueError, SyntaxError):
            params[name] = value  # a bare string
    return params


def run_benchmark_cli(args: argparse.Namespace) -> int:
    """Run the ``benchmark`` sub-command from parsed arguments.

    Runs (or resumes) :func:`~skeegvid.evaluation.runner.run_benchmark` once
    per protocol unless ``--report-only``, then writes the report with
    :func:`~skeegvid.evaluation.report.make_report`. Missing data, a folder
    locked by another call and bad arguments print one message (no
    traceback, unless ``--raise-errors``).

    Parameters
    ----------
    args : argparse.Namespace
        From the parser of :func:`add_benchmark_parser`.

    Returns
    -------
    int
        The exit code: 1 if the output folder holds no results, 2 if the
        benchmark could not run, 130 after Ctrl-C.
    """
    from pathlib import Path

    from .driver import Interrupted
    from .results import FolderLockedError

    out = Path(args.out)
    if not args.report_only:
        try:
            _run_protocols(args, out)
        except Interrupted as err:
            print(f"skeegvid benchmark: {err}.", file=sys.stderr)
            return 130
        except (FileNotFoundError, FolderLockedError, ValueError, ImportError) as err:
            if args.raise_errors:
                raise
            print(f"skeegvid benchmark: {err}", file=sys.stderr)
            return 2
    csv = out / "results.csv"
    if not csv.is_file():
        print(f"No results in {out}.", file=sys.stderr)
        return 1
    from .report import make_report

    report = make_report(csv, out)
    print(f"Report: {report}")
    return 0


def _run_protocols(args: argparse.Namespace, out) -> None:
    """:func:`~skeegvid.evaluation.runner.run_benchmark` for each of ``--protocol``."""
    from .grid import _parse_list
    from .runner import run_benchmark

    for protocol in _parse_list(args.protocol):
        run_benchmark(
            args.dataset,
            protocol,
            models=args.models,
            pretrain=args.pretrain,
            seeds=args.seeds,
            budget=args.budget,
            out=out,
            device=args.device,
            subjects=args.subjects,
            lambda_cls=args.lambda_cls,
            predictor=args.predictor,
            objective=args.objective,
            stage1_data=getattr(args, "stage1_data", None),
            label_fraction=getattr(args, "label_fraction", None),
            max_epochs=args.max_epochs,
            patience=args.patience,
            data_path=args.data,
            estimator_params=_parse_params(getattr(args, "param", [])),
            verbose=not args.quiet,
            epoch_log=getattr(args, "verbose", False),
            stop_by=getattr(args, "stop_by", None),
            raise_errors=args.raise_errors,
            n_jobs=getattr(args, "n_jobs", 1),
            scheduler=getattr(args, "scheduler", None),
            threads=getattr(args, "threads", 1),
            checkpoint_dir=getattr(args, "checkpoint_dir", None),
        )
