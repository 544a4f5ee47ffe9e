"""The ``skeegvid`` command."""

from __future__ import annotations

import argparse
import json
import sys

from ._version import __version__
from .evaluation.cli import add_benchmark_parser, run_benchmark_cli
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
