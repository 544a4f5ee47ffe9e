"""Units on real data: BCI IV-2b in Volts, in µV, and as mne.Epochs.

The same recordings, fed WITHOUT ``make_preprocessing`` (so nothing else
standardises them), to ``EEGVIDClassifier("EEGNetv4", pretrain=False)``:

- ``V``: ``load_bciciv2b`` as it comes (Volts), default ``scaling="global"``;
- ``uV``: the same × 1e6;
- ``epochs``: the Volts wrapped in ``mne.EpochsArray``;
- ``V, scaling=None``: Volts with the input scaling off (the behaviour before
  input scaling existed: what users got silently).

Within-subject T → E (sessions 01T–03T train, 04E–05E test), one seed per
subject. Writes ``units_2b.json`` and ``units_2b.md`` under ``--out``::

    python benchmarks/units_2b.py --subjects 1 2 3 --epochs 30 --out benchmarks/results
"""

from __future__ import annotations

import argparse
import json
import time
import warnings
from pathlib import Path

import numpy as np
import torch

from skeegvid import EEGVIDClassifier
from skeegvid.datasets import load_bciciv2b

ARMS = ("V", "uV", "epochs", "V, scaling=None")


def _epochs(X):
    import mne

    info = mne.create_info(["C3", "Cz", "C4"], 250.0, ch_types="eeg")
    return mne.EpochsArray(X, info, verbose="error")


def run_subject(subject: int, epochs: int, seed: int) -> dict:
    X, y, meta = load_bciciv2b(subjects=[subject])
    train = meta["session"].str.endswith("T").to_numpy()
    out = {}
    for arm in ARMS:
        kw = dict(sfreq=250, max_epochs=epochs, patience=10, lr=1e-3, verbose=0, random_state=seed)
        if arm == "V, scaling=None":
            kw["scaling"] = None
        clf = EEGVIDClassifier("EEGNetv4", pretrain=False, **kw)
        X_arm = X * 1e6 if arm == "uV" else X
        if arm == "epochs":
            X_tr, X_te = _epochs(X_arm[train]), _epochs(X_arm[~train])
        else:
            X_tr, X_te = X_arm[train], X_arm[~train]
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            clf.fit(X_tr, y[train])
        out[arm] = {
            "trial_accuracy": clf.score(X_te, y[~train]),
            "window_accuracy": clf.score_windows(X_te, y[~train]),
            "fit_seconds": time.perf_counter() - t0,
            "epochs_run": len(clf.history_),
        }
        print(
            f"subject {subject} {arm:16s} trial {out[arm]['trial_accuracy']:.3f} "
            f"window {out[arm]['window_accuracy']:.3f}",
            flush=True,
        )
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--subjects", type=int, nargs="+", default=[1, 2, 3])
    parser.add_argument("--epochs", type=int, default=30)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--out", default="benchmarks/results")
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "units_2b.json"
    results = json.loads(path.read_text()) if path.exists() else {}
    for subject in args.subjects:
        if str(subject) in results:  # resumable
            continue
        results[str(subject)] = run_subject(subject, args.epochs, args.seed)
        path.write_text(json.dumps(results, indent=2))
    lines = [
        "# Units on real BCI IV-2b (EEGNet, no preprocessing, within-subject T -> E)",
        "",
        f"`python benchmarks/units_2b.py --subjects {' '.join(map(str, args.subjects))} "
        f"--epochs {args.epochs}`; seed {args.seed}, {args.threads} torch thread(s), CPU. "
        "Accuracy % (trial / 1-s window).",
        "",
        "| subject | " + " | ".join(ARMS) + " |",
        "|---|" + "---|" * len(ARMS),
    ]
    for subject, arms in sorted(results.items(), key=lambda kv: int(kv[0])):
        cells = [
            f"{100 * arms[a]['trial_accuracy']:.1f} / {100 * arms[a]['window_accuracy']:.1f}"
            for a in ARMS
        ]
        lines.append(f"| {subject} | " + " | ".join(cells) + " |")
    means = [np.mean([100 * r[a]["trial_accuracy"] for r in results.values()]) for a in ARMS]
    lines.append("| mean (trial) | " + " | ".join(f"{m:.1f}" for m in means) + " |")
    (out / "units_2b.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
