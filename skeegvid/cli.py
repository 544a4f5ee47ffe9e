"""The ``skeegvid`` command."""

from __future__ import annotations

import argparse
import json
import sys

from ._version import __version__
from .moabb_cli import add_moabb_pipelines_parser

__all__ = ["add_benchmark_parser", "build_parser", "main", "run_benchmark_cli"]


class _HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Show ``(default: ...)`` unless the help already states it or there is none."""

    def _get_help_string(self, action):
        text = (action.help or "").strip()
        no_default = action.default is None or action.default is False
        if "default" in text or no_default or action.default is argparse.SUPPRESS:
            return text
        return f"{text} (default: %(default)s)"


class _Parser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose help shows the defaults (sub-commands included)."""

    def __init__(self, *args, formatter_class=_HelpFormatter, **kwargs):
        super().__init__(*args, formatter_class=formatter_class, **kwargs)

    def add_argument(self, *args, **kwargs):  # noqa: D102
        action = super().add_argument(*args, **kwargs)
        shown = action.default is not None and action.default is not False
        if action.help is None and action.option_strings and shown:
            # argparse prints no help line, hence no default, for an option without help.
            action.help = "(default: %(default)s)"
        return action


#: Demo flags that ``--smoke`` changes: flag destination -> DemoConfig field.
_SIZE_FLAGS = {
    "days": "n_days",
    "trials_per_day": "n_trials_per_day",
    "epochs": "max_epochs",
    "patience": "patience",
}


def _add_demo(subparsers) -> None:
    from .demo import SMOKE, DemoConfig

    d = DemoConfig()
    p = subparsers.add_parser(
        "demo",
        help="EEG-VID with and without Stage 1 on simulated VIG-48 (the main job).",
        description=(
            "Train EEG-VID with and without Stage 1 on simulated VIG-48 recording days, "
            "test on a held-out day, report Top-1/Top-5 window and trial accuracy against "
            "chance and the 4-object candidate selection accuracy; write a JSON and figures. "
            "About 2.5 min of CPU time with the defaults; --smoke runs every step in "
            "under a minute."
        ),
    )

    def size(flag, dest, type_, text):
        # SUPPRESS: absent unless given, so that --smoke can pick its own value.
        p.add_argument(
            flag,
            type=type_,
            default=argparse.SUPPRESS,
            help=f"{text} (default: {getattr(d, _SIZE_FLAGS[dest])}; "
            f"with --smoke: {SMOKE[_SIZE_FLAGS[dest]]})",
        )

    p.add_argument(
        "--smoke",
        action="store_true",
        help="smoke size: fewer days, trials and epochs, every step still runs (under a minute)",
    )
    size("--days", "days", int, "recording days (last = test)")
    size("--trials-per-day", "trials_per_day", int, "cues per recording day")
    p.add_argument(
        "--signal", type=float, default=d.signal_strength, help="planted signal strength"
    )
    size("--epochs", "epochs", int, "max epochs of each stage")
    size("--patience", "patience", int, "early-stopping patience (epochs)")
    p.add_argument("--latent-dim", type=int, default=d.latent_dim, help="latent dimension")
    p.add_argument("--lr-stage1", type=float, default=d.lr_stage1, help="Stage 1 learning rate")
    p.add_argument("--lr-stage2", type=float, default=d.lr_stage2, help="Stage 2 learning rate")
    p.add_argument(
        "--full-encoder",
        action="store_true",
        help="use the EEG-VID encoder's full default size (slower) instead of the demo's small one",
    )
    p.add_argument("--objects", type=int, default=d.n_objects, help="candidates per scene")
    p.add_argument("--seed", type=int, default=d.seed, help="random seed")
    p.add_argument(
        "--threads",
        type=int,
        default=d.threads,
        metavar="N",
        help="torch threads (default: 1, which gives the README's numbers and does not "
        "oversubscribe a busy machine; more can be faster on idle cores; 0 = torch's own)",
    )
    p.add_argument("--device", default=d.device, help="torch device, e.g. cuda")
    p.add_argument("--out", default=d.out, help="output folder")
    p.add_argument("-q", "--quiet", action="store_true", help="print only the final table")
    p.add_argument("-v", "--verbose", action="store_true", help="also print skorch epoch logs")
    p.set_defaults(func=_run_demo)


def _run_demo(args) -> int:
    from .demo import DemoConfig, format_table, run_demo

    if args.threads is not None and args.threads < 0:
        raise SystemExit(f"skeegvid demo: --threads must be >= 0, got {args.threads}.")
    options = dict(
        signal_strength=args.signal,
        latent_dim=args.latent_dim,
        lr_stage1=args.lr_stage1,
        lr_stage2=args.lr_stage2,
        n_objects=args.objects,
        seed=args.seed,
        device=args.device,
        threads=args.threads or None,
        out=args.out,
        verbose=0 if args.quiet else (2 if args.verbose else 1),
    )
    options.update(
        {field: getattr(args, dest) for dest, field in _SIZE_FLAGS.items() if hasattr(args, dest)}
    )
    cfg = DemoConfig.smoke_test(**options) if args.smoke else DemoConfig(**options)
    if args.full_encoder:
        cfg.encoder = {}
    results = run_demo(cfg)
    if args.quiet:
        print(format_table(results))
    return 0


def _add_simulate(subparsers) -> None:
    p = subparsers.add_parser(
        "simulate",
        help="Generate simulated VIG-48 data and print (or save) a summary.",
        description="Simulate the VIG-48 task (4 channels, 6x8 grid, 3-6 s cues, several days).",
    )
    p.add_argument("--days", type=int, default=3, help="recording days")
    p.add_argument("--trials-per-day", type=int, default=96, help="cues per recording day")
    p.add_argument("--signal", type=float, default=1.0, help="planted signal strength")
    p.add_argument("--seed", type=int, default=0, help="random seed")
    p.add_argument(
        "--save",
        default=None,
        help="write the trials to this .npz file (skeegvid.datasets.save_trials; read it with "
        "skeegvid.datasets.load_trials or 'skeegvid online --replay')",
    )
    p.set_defaults(func=_run_simulate)


def _run_simulate(args) -> int:
    import numpy as np

    from .datasets import simulate_vig48

    sim = simulate_vig48(
        n_days=args.days,
        n_trials_per_day=args.trials_per_day,
        signal_strength=args.signal,
        random_state=args.seed,
    )
    lengths = np.array([x.shape[1] for x in sim.X]) / sim.sfreq
    summary = {
        "n_trials": int(len(sim.y)),
        "channels": list(sim.ch_names),
        "sfreq": float(sim.sfreq),
        "grid_shape": list(sim.grid_shape),
        "days": np.bincount(sim.day).tolist(),
        "cue_seconds": [float(lengths.min()), float(lengths.mean()), float(lengths.max())],
        "n_cells_seen": int(len(np.unique(sim.y))),
    }
    print(json.dumps(summary, indent=2))
    if args.save:
        from .datasets import save_trials

        # Trials of 3-6 s: one concatenated array plus lengths, which loads without pickle.
        save_trials(args.save, sim.X, sim.y, sim.sfreq, day=sim.day)
        print(f"Saved to {args.save}")
    return 0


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
    from .evaluation.results import OBJECTIVES
    from .evaluation.runner import ARMS, BUDGETS, DEFAULT_MODELS

    p = subparsers.add_parser(
        "benchmark",
        help="Run the study's protocols (models x Stage 1 x seeds) and write a report.",
        description=(
            "Run (or resume) a benchmark grid and write results.csv/json, report.md and "
            "gains.png. Budgets: quick = max_epochs 30, patience 10, seeds 0-2 (a first look "
            "on a 2-core CPU); cpu = max_epochs 150, patience 10, lr 1e-3 in both stages, "
            "seeds 0-4 (converges on a 2-core CPU); paper = the study's policy: max_epochs "
            "10,000, patience 100, seeds 0-4. --pretrain all adds the compute-matched plain "
            "arm (as many epochs as the Stage 1 run's two stages)."
        ),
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
    p.add_argument("--device", default="cpu", help="cpu or cuda")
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
    p.add_argument(
        "--threads",
        type=int,
        default=None,
        help="torch threads (default: torch's); on a shared CPU use the free cores",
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
        "passed; or an ISO date-time); the expected duration is the median of the arm's "
        "latest runs in results.csv",
    )
    p.add_argument("--report-only", action="store_true", help="only rewrite the report")
    p.add_argument("--raise-errors", action="store_true", help="stop at the first failure")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.add_argument(
        "-v",
        "--verbose",
        action="store_true",
        help="also print each fit's epoch log (both stages); changes no result",
    )
    p.set_defaults(func=run_benchmark_cli)
    return p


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
    :func:`~skeegvid.evaluation.report.make_report`.

    Returns
    -------
    int
        The exit code: 1 if the output folder holds no results.
    """
    from pathlib import Path

    from .evaluation.report import make_report
    from .evaluation.runner import _parse_list, run_benchmark

    out = Path(args.out)
    if getattr(args, "threads", None):
        import torch

        torch.set_num_threads(int(args.threads))
    if not args.report_only:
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
            )
    csv = out / "results.csv"
    if not csv.is_file():
        print(f"No results in {out}.", file=sys.stderr)
        return 1
    report = make_report(csv, out)
    print(f"Report: {report}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``skeegvid`` command."""
    parser = _Parser(
        prog="skeegvid",
        description="Task-guided latent predictive pretraining (EEG-VID) for EEG decoding.",
    )
    parser.add_argument("--version", action="version", version=f"skeegvid {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    _add_demo(subparsers)
    _add_simulate(subparsers)
    add_benchmark_parser(subparsers)
    from .online.cli import add_online_parser

    add_online_parser(subparsers)
    __import__("skeegvid.cli_model").cli_model.add_model_parsers(subparsers)  # fit, predict
    add_moabb_pipelines_parser(subparsers)
    return parser


def main(argv=None) -> int:
    """Entry point of the ``skeegvid`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    from ._runtime import known_warnings_hidden

    with known_warnings_hidden():  # the command's run only, not its caller's process
        return int(args.func(args) or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
