"""``skeegvid fit`` and ``skeegvid predict``: train, save and apply a model without Python.

``fit`` reads labelled trials (a ``.npz`` file, or the local BCI IV-2b export),
fits one of the benchmark's networks with or without Stage 1, and writes it in
the safe format of :func:`skeegvid.persistence.save` (no pickle), which
``skeegvid online --model`` and :func:`skeegvid.persistence.load` read.
``predict`` applies a saved model to a ``.npz`` of trials and writes one row
per trial: the predicted class and each class's probability.

A ``.npz`` of trials holds either a 3-D ``X`` of shape
``(n_trials, n_chans, n_times)``, or variable-length trials laid end to end:
``X_concat`` of shape ``(n_chans, total_samples)`` with ``lengths`` of shape
``(n_trials,)`` (samples per trial), as :func:`skeegvid.datasets.save_trials`
and ``skeegvid simulate --save`` write them. It also holds ``sfreq`` and, for ``fit``,
labels ``y``; ``ch_names`` is optional. Files are read with
``allow_pickle=False``: a ``.npz`` cannot run code.
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import numpy as np

__all__ = ["Trials", "add_model_parsers", "read_trials"]

#: ``--data`` values that name a local dataset instead of a file.
DATASETS = ("bciciv2b",)


class Trials:
    """Trials read for ``fit`` or ``predict``.

    Parameters
    ----------
    X : ndarray or list of ndarray
        ``(n_trials, n_chans, n_times)``, or a list of ``(n_chans, n_times_i)``.
    y : ndarray or None
        One label per trial.
    sfreq : float
        Sampling rate in Hz.
    ch_names : list of str or None
        Channel names, when the source has them.
    """

    def __init__(self, X, y, sfreq: float, ch_names=None):
        self.X = X
        self.y = y
        self.sfreq = sfreq
        self.ch_names = ch_names

    def __len__(self) -> int:
        return len(self.X)


def _input_error(message: str) -> SystemExit:
    print(f"skeegvid: {message}", file=sys.stderr)
    return SystemExit(2)


def read_trials(path: str | Path) -> Trials:
    """Read a ``.npz`` of trials with :func:`skeegvid.datasets.load_trials` (no pickle).

    Parameters
    ----------
    path : path-like
        The ``.npz`` file: a 3-D ``X``, or ``X_concat`` with ``lengths``;
        ``sfreq``; ``y`` (optional here: ``fit`` asks for it); optionally ``ch_names``.

    Returns
    -------
    Trials

    Raises
    ------
    ValueError
        If a key is missing, the file would need pickle, or the shapes do not fit.
    """
    from .datasets.trialfile import load_trials

    read = load_trials(path, require_labels=False)
    names = read.extra.get("ch_names")
    ch_names = [str(c) for c in names] if names is not None else None
    return Trials(read.X, read.y, read.sfreq, ch_names)


def _load(args) -> Trials:
    """The trials that ``--data`` (and ``--subjects``/``--sessions``) name."""
    if args.data in DATASETS and not Path(args.data).exists():
        from .datasets import load_bciciv2b

        try:
            X, y, _ = load_bciciv2b(args.subjects, args.sessions)
        except (FileNotFoundError, ValueError) as error:
            raise _input_error(str(error)) from None
        return Trials(X, y, 250.0, ["C3", "Cz", "C4"])
    if args.subjects or args.sessions:
        raise _input_error("--subjects and --sessions go with --data bciciv2b, not a file.")
    if not Path(args.data).is_file():
        raise _input_error(f"no such file: {args.data} (or name a dataset: {list(DATASETS)})")
    try:
        return read_trials(args.data)
    except (ValueError, KeyError, OSError) as error:
        raise _input_error(str(error)) from None


def _add_data(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--data",
        "--dataset",
        required=True,
        metavar="FILE_OR_DATASET",
        help="a .npz of trials (X, sfreq, y; see 'skeegvid fit --help') or 'bciciv2b', "
        "the local BCI IV-2b export",
    )
    p.add_argument("--subjects", type=int, nargs="+", help="bciciv2b subjects (default: all)")
    p.add_argument("--sessions", nargs="+", help="bciciv2b sessions, e.g. 01T 02T (default: all)")
    p.add_argument("--threads", type=int, default=1, metavar="N", help="torch threads")
    p.add_argument("--device", default="cpu", help="torch device, e.g. cuda")


def _threads(args):
    from ._runtime import TorchThreads

    if args.threads < 1:
        raise _input_error(f"--threads must be >= 1, got {args.threads}.")
    return TorchThreads(args.threads)


def _run_fit(args) -> int:
    from .evaluation.grid import BUDGETS, NETWORKS, make_estimator
    from .persistence import save

    out = Path(args.out)
    if out.exists() and not args.overwrite:
        raise _input_error(f"{out} exists; pass --overwrite to replace it.")
    trials = _load(args)
    if trials.y is None:
        raise _input_error(f"{args.data} has no labels 'y': fit needs one label per trial.")
    stage = "Stage 1 + Stage 2" if args.pretrain else "Stage 2 only"
    budget = BUDGETS[args.budget]
    epochs = args.epochs or budget["max_epochs"]
    print(
        f"Fitting {args.model} ({NETWORKS[args.model]}, {stage}) on {len(trials)} trials at "
        f"{trials.sfreq:g} Hz, classes {sorted(set(np.asarray(trials.y).tolist()))}; "
        f"budget {args.budget}: up to {epochs} epoch{'s' * (epochs != 1)} per stage, "
        f"seed {args.seed}.",
        flush=True,
    )
    with _threads(args):
        model = make_estimator(
            args.model,
            pretrain=args.pretrain,
            seed=args.seed,
            sfreq=trials.sfreq,
            budget=args.budget,
            device=args.device,
            max_epochs=args.epochs,
            patience=args.patience,
            verbose=int(not args.quiet),
            causal=args.causal,
        )
        model.fit(trials.X, trials.y)
    save(model, out, overwrite=args.overwrite)
    clf = model[-1]
    print(
        f"Saved to {out} (Stage 2 kept epoch {clf.selected_epoch_} of {clf.n_epochs_}). "
        f"Next: skeegvid predict --model {out} --data FILE, or skeegvid online --model {out}.",
        flush=True,
    )
    return 0


def _run_predict(args) -> int:
    from .persistence import load

    trials = _load(args)
    try:
        model = load(args.model, device=args.device)
    except (FileNotFoundError, ValueError) as error:
        raise _input_error(f"cannot load the model {args.model}: {error}") from None
    with _threads(args):
        proba = model.predict_proba(trials.X)
    classes = model.classes_
    labels = classes[np.argmax(proba, axis=1)]
    header = ["trial", "prediction", *(f"p_{c}" for c in classes)]
    rows = [
        [i, label, *(f"{p:.6f}" for p in row)] for i, (label, row) in enumerate(zip(labels, proba))
    ]
    if trials.y is not None:
        header.append("true")
        rows = [[*row, t] for row, t in zip(rows, trials.y)]
    if args.out:
        with open(args.out, "w", newline="") as f:
            csv.writer(f).writerows([header, *rows])
    else:
        csv.writer(sys.stdout).writerows([header, *rows])
    summary = f"{len(labels)} trials predicted"
    if trials.y is not None:
        summary += f"; accuracy {100 * np.mean(labels == np.asarray(trials.y)):.2f} %"
    print(summary + (f"; wrote {args.out}" if args.out else ""), file=sys.stderr, flush=True)
    return 0


def add_model_parsers(subparsers) -> None:
    """Add the ``fit`` and ``predict`` sub-commands.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        What ``ArgumentParser.add_subparsers`` returned.
    """
    from .evaluation.grid import BUDGETS, NETWORKS

    p = subparsers.add_parser(
        "fit",
        help="Fit a model on labelled trials and save it (safe format, no pickle).",
        description=(
            "Fit one network, with Stage 1 (the default) or without (--no-pretrain), on "
            "labelled trials, and save it with skeegvid.persistence.save for 'skeegvid "
            "predict' and 'skeegvid online'. A .npz holds X (n_trials, n_chans, n_times), or "
            "X_concat (n_chans, total_samples) with lengths (n_trials,), as 'skeegvid "
            "simulate --save' and skeegvid.datasets.save_trials write it; sfreq; y; optionally "
            "ch_names. It is read with allow_pickle=False."
        ),
    )
    _add_data(p)
    p.add_argument("--model", choices=list(NETWORKS), default="eegvid", help="the network")
    p.add_argument("--out", required=True, metavar="MODEL", help="folder or .zip to write")
    p.add_argument(
        "--pretrain",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="run Stage 1 before Stage 2",
    )
    p.add_argument(
        "--budget", choices=list(BUDGETS), default="quick", help="training caps and rates"
    )
    p.add_argument("--epochs", type=int, help="max epochs per stage (default: the budget's)")
    p.add_argument("--patience", type=int, help="early-stopping patience (default: the budget's)")
    p.add_argument("--seed", type=int, default=0, help="random seed (split, init, shuffling)")
    p.add_argument(
        "--causal",
        action="store_true",
        help="train behind causal filters, as 'skeegvid online' filters (for a live model)",
    )
    p.add_argument("--overwrite", action="store_true", help="replace an existing --out")
    p.add_argument("-q", "--quiet", action="store_true", help="no epoch tables")
    p.set_defaults(func=_run_fit)

    p = subparsers.add_parser(
        "predict",
        help="Apply a saved model to trials: one CSV row per trial.",
        description=(
            "Load a model written by 'skeegvid fit' (or skeegvid.persistence.save) and print "
            "or write one CSV row per trial: the predicted class and each class's "
            "probability (and the true label when the data have y)."
        ),
    )
    _add_data(p)
    p.add_argument("--model", required=True, metavar="MODEL", help="folder or .zip to load")
    p.add_argument("--out", metavar="CSV", help="write the CSV here instead of stdout")
    p.set_defaults(func=_run_predict)
