"""The ``skeegvid`` command."""

from __future__ import annotations

import argparse
import json
import sys

from ._version import __version__

__all__ = ["build_parser", "main"]


def _add_demo(subparsers) -> None:
    from .demo import DemoConfig

    d = DemoConfig()
    p = subparsers.add_parser(
        "demo",
        help="EEG-VID with and without Stage 1 on simulated VIG-48 (the main job).",
        description=(
            "Train EEG-VID with and without Stage 1 on simulated VIG-48 recording days, "
            "test on a held-out day, report Top-1/Top-5 window and trial accuracy against "
            "chance and the 4-object candidate selection accuracy; write a JSON and figures."
        ),
    )
    p.add_argument("--days", type=int, default=d.n_days, help="recording days (last = test)")
    p.add_argument("--trials-per-day", type=int, default=d.n_trials_per_day)
    p.add_argument(
        "--signal", type=float, default=d.signal_strength, help="planted signal strength"
    )
    p.add_argument("--epochs", type=int, default=d.max_epochs, help="max epochs of each stage")
    p.add_argument("--patience", type=int, default=d.patience)
    p.add_argument("--latent-dim", type=int, default=d.latent_dim)
    p.add_argument("--lr-stage1", type=float, default=d.lr_stage1)
    p.add_argument("--lr-stage2", type=float, default=d.lr_stage2)
    p.add_argument(
        "--full-encoder",
        action="store_true",
        help="use the EEG-VID encoder's full default size (slower) instead of the demo's small one",
    )
    p.add_argument("--objects", type=int, default=d.n_objects, help="candidates per scene")
    p.add_argument("--seed", type=int, default=d.seed)
    p.add_argument("--device", default=d.device, help="torch device, e.g. cuda")
    p.add_argument("--out", default=d.out, help="output folder")
    p.add_argument("-q", "--quiet", action="store_true", help="print only the final table")
    p.add_argument("-v", "--verbose", action="store_true", help="also print skorch epoch logs")
    p.set_defaults(func=_run_demo)


def _run_demo(args) -> int:
    from .demo import DemoConfig, run_demo

    cfg = DemoConfig(
        n_days=args.days,
        n_trials_per_day=args.trials_per_day,
        signal_strength=args.signal,
        max_epochs=args.epochs,
        patience=args.patience,
        latent_dim=args.latent_dim,
        lr_stage1=args.lr_stage1,
        lr_stage2=args.lr_stage2,
        n_objects=args.objects,
        seed=args.seed,
        device=args.device,
        out=args.out,
        verbose=0 if args.quiet else (2 if args.verbose else 1),
    )
    if args.full_encoder:
        cfg.encoder = {}
    results = run_demo(cfg)
    if args.quiet:
        from .demo import format_table

        print(format_table(results))
    return 0


def _add_simulate(subparsers) -> None:
    p = subparsers.add_parser(
        "simulate",
        help="Generate simulated VIG-48 data and print (or save) a summary.",
        description="Simulate the VIG-48 task (4 channels, 6x8 grid, 3-6 s cues, several days).",
    )
    p.add_argument("--days", type=int, default=3)
    p.add_argument("--trials-per-day", type=int, default=96)
    p.add_argument("--signal", type=float, default=1.0)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--save", default=None, help="write the trials to this .npz file")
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
        np.savez_compressed(
            args.save, X=np.array(sim.X, dtype=object), y=sim.y, day=sim.day, sfreq=sim.sfreq
        )
        print(f"Saved to {args.save}")
    return 0


def _add_benchmark(subparsers) -> None:
    try:
        from .benchmark import add_benchmark_parser
    except ImportError:  # pragma: no cover - benchmark module optional during development
        return
    add_benchmark_parser(subparsers)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``skeegvid`` command."""
    parser = argparse.ArgumentParser(
        prog="skeegvid",
        description="Task-guided latent predictive pretraining (EEG-VID) for EEG decoding.",
    )
    parser.add_argument("--version", action="version", version=f"skeegvid {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    _add_demo(subparsers)
    _add_simulate(subparsers)
    _add_benchmark(subparsers)
    return parser


def main(argv=None) -> int:
    """Entry point of the ``skeegvid`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    return int(args.func(args) or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
