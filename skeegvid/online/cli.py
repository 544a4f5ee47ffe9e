"""``skeegvid online``: decode a live LSL stream, or replay a recording through one."""

from __future__ import annotations

import argparse
import json
import sys
import warnings

__all__ = ["add_online_parser", "run_online_cli"]


def add_online_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``online`` sub-command to an ``argparse`` subparsers object.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction

    Returns
    -------
    argparse.ArgumentParser
        The sub-parser; its ``func`` is :func:`run_online_cli`.
    """
    p = subparsers.add_parser(
        "online",
        help="Decode a live LSL stream window by window (or replay a recording through one).",
        description=(
            "Decode an LSL stream with a saved skeegvid model (skeegvid.save): one decision per "
            "1-s window, with causal preprocessing and an incremental encoder cache. --stream "
            "decodes a device (muselsl and OpenBCI publish LSL); --replay plays a recording "
            "(any file mne.io.read_raw reads, or a .npz of 'skeegvid simulate --save') through "
            "mne-lsl's PlayerLSL on localhost and scores the decisions against its annotations. "
            "Ends with a latency summary. Needs mne-lsl: pip install 'skeegvid[online]'."
        ),
    )
    p.add_argument("--model", required=True, help="a folder or .zip written by skeegvid.save")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--stream", help="name of the LSL stream to decode")
    src.add_argument("--replay", metavar="FILE", help="recording to replay through PlayerLSL")
    p.add_argument(
        "--markers",
        default="auto",
        help="marker (annotation) stream name; 'auto': '<stream>-annotations' if it exists; 'none'",
    )
    p.add_argument(
        "--align",
        default=None,
        choices=["stream", "markers"],
        help="windows back to back, or from each marker (default: markers when "
        "replaying a file with annotations, else stream)",
    )
    p.add_argument("--tmin", type=float, default=0.0, help="trial start after its marker (s)")
    p.add_argument(
        "--trial-windows",
        type=int,
        default=None,
        help="windows per trial (default: until the next marker)",
    )
    p.add_argument("--picks", default=None, help="comma-separated stream channels, model order")
    p.add_argument(
        "--unit-scale",
        type=float,
        default=1.0,
        help="factor for the raw samples, e.g. 1e6 for a stream in V, model in µV",
    )
    p.add_argument(
        "--passes",
        type=int,
        default=1,
        choices=[1, 2],
        help="causal band-pass passes (2 matches the offline magnitude response)",
    )
    p.add_argument("--chunk-size", type=int, default=10, help="samples per replayed chunk")
    p.add_argument("--duration", type=float, default=None, help="stop after this many seconds")
    p.add_argument(
        "--timeout",
        type=float,
        default=5.0,
        help="seconds without samples before the stream counts as stopped",
    )
    p.add_argument(
        "--outlet",
        default=None,
        metavar="NAME",
        help="publish every decision as an LSL stream of this name (class probabilities, "
        "label index or -1, trial flag, segment; stamped with the window's last sample)",
    )
    p.add_argument("--threads", type=int, default=1, metavar="N", help="torch threads")
    p.add_argument("--no-accelerate", action="store_true", help="run the network eagerly")
    p.add_argument("--json", default=None, metavar="PATH", help="write the summary here")
    p.add_argument("-q", "--quiet", action="store_true", help="print only the summary")
    p.set_defaults(func=run_online_cli)
    return p


def _printer(quiet: bool):
    from .results import RunningAccuracy

    accuracy = {"window": RunningAccuracy(), "trial": RunningAccuracy()}

    def show(d) -> None:
        accuracy[d.kind].update(d)
        if quiet:
            return
        true = "" if d.true_label is None else f"  true {d.true_label}"
        p = float(d.proba.max())
        if d.kind == "window":
            flag = f"  filled {d.n_filled}" if d.n_filled else ""
            print(
                f"window {d.index:5d}  t={d.t_end:10.3f}  pred {d.label}  p={p:.2f}{true}  "
                f"acc {accuracy['window']}  latency {1e3 * d.latency:.1f} ms{flag}",
                flush=True,
            )
        else:
            print(
                f"trial  {d.segment:5d}  {d.n_windows} windows  pred {d.label}  p={p:.2f}{true}  "
                f"trial acc {accuracy['trial']}",
                flush=True,
            )

    return show, accuracy


def _summary_lines(summary: dict) -> list[str]:
    lat, lag = summary["latency"], summary["lag"]
    lines = []
    if lat["n"]:
        lines.append(
            f"latency (window's last sample received -> decision): median {lat['median_ms']:.2f} "
            f"ms, p95 {lat['p95_ms']:.2f} ms, max {lat['max_ms']:.2f} ms over {lat['n']} windows"
        )
    if lag["n"]:
        lines.append(
            f"lag (stream timestamp of the last sample -> decision): median "
            f"{lag['median_ms']:.1f} ms, p95 {lag['p95_ms']:.1f} ms"
        )
    if summary.get("n_trial_markers") is not None:
        lines.append(
            f"trials decided: {summary['n_trials']} of the {summary['n_trial_markers']} "
            "in the recording"
        )
    for level in ("window", "trial"):
        acc = summary.get(f"{level}_accuracy")
        if acc is not None:
            lines.append(f"{level} accuracy against the markers: {100 * acc:.1f}%")
    if summary.get("realtime_factor"):
        lines.append(f"the decoder ran {summary['realtime_factor']:.0f}x faster than real time")
    if summary.get("stop_reason"):
        lines.append(f"stopped: {summary['stop_reason']}")
    return lines


def run_online_cli(args: argparse.Namespace) -> int:
    """Run the ``online`` sub-command; returns the exit code (2 on a clear input error)."""
    from .._runtime import TorchThreads
    from .source import ChannelMismatchError, quiet_liblsl

    quiet_liblsl()
    show, accuracy = _printer(args.quiet)
    params = dict(
        tmin=args.tmin,
        trial_windows=args.trial_windows,
        unit_scale=args.unit_scale,
        passes=args.passes,
        accelerate=not args.no_accelerate,
        timeout=args.timeout,
        threads=args.threads,
        outlet=args.outlet,
        picks=None if args.picks is None else [c.strip() for c in args.picks.split(",")],
    )
    try:
        # The decoder sets torch's threads; give the caller's setting back afterwards.
        with warnings.catch_warnings(), TorchThreads(None):
            _show_online_warnings()
            summary = _replay(args, params, show) if args.replay else _live(args, params, show)
    except ImportError as err:
        if "mne-lsl" not in str(err):
            raise
        print(err, file=sys.stderr)  # mne-lsl missing: the message says what to install
        return 2
    except (ChannelMismatchError, ValueError, RuntimeError, FileNotFoundError, TypeError) as err:
        print(f"skeegvid online: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("skeegvid online: interrupted", file=sys.stderr)
        return 130
    for line in _summary_lines(summary):
        print(line)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump(summary, f, indent=2, default=str)
    return 0


def _show_online_warnings() -> None:
    from .results import OnlineWarning

    def show(message, category, filename, lineno, file=None, line=None):
        print(f"warning: {message}", file=sys.stderr, flush=True)

    warnings.simplefilter("always", OnlineWarning)
    warnings.showwarning = show


def _replay(args, params, show) -> dict:
    from .playback import read_recording, replay

    raw = read_recording(args.replay)
    params = {k: v for k, v in params.items() if k != "timeout"}  # a replay ends by itself
    align = args.align or ("markers" if len(raw.annotations) else "stream")
    result = replay(
        args.model,
        raw,
        chunk_size=args.chunk_size,
        callback=show,
        align=align,
        player_process=True,
        **params,
    )
    return result.summary()


def _live(args, params, show) -> dict:
    from .decoder import OnlineDecoder
    from .playback import _result

    markers = None if args.markers.lower() == "none" else args.markers
    import time

    began = time.perf_counter()
    decoder = OnlineDecoder(
        args.model,
        args.stream,
        marker_stream=markers,
        align=args.align or "stream",
        callback=show,
        **params,
    )
    try:
        decoder.run(duration=args.duration)
    except KeyboardInterrupt:
        decoder.stop_reason = "interrupted"
    finally:
        decoder.close()
    n = decoder.ring.n_total
    result = _result(decoder, n / decoder.sfreq, time.perf_counter() - began, decoder.stop_reason)
    return result.summary()
