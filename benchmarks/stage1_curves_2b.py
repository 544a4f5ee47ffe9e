"""Stage 1 learning curves on pooled BCI IV-2b: loss, scale-free error, collapse.

Fits ``TLPPretrainer`` on the pooled training sessions (01T–03T of all nine
subjects, ``make_preprocessing`` first) with early stopping OFF, so every
epoch is seen, and writes per epoch: the raw validation loss (what early
stopping monitors today), the scale-free latent error ``valid_latent_nmse``,
the validation aux accuracy, and the variance and participation ratio of the
online and target latents. It marks the epoch that early stopping on the raw
loss would restore. Writes ``stage1_curves_2b_<backbone>.{json,md,png}``::

    python benchmarks/stage1_curves_2b.py --backbone EEGNet --epochs 30
"""

from __future__ import annotations

import argparse
import json
import time
import warnings
from pathlib import Path

import numpy as np
import torch

from skeegvid import TLPPretrainer, make_preprocessing
from skeegvid.datasets import load_bciciv2b

COLUMNS = [
    "valid_loss",
    "valid_latent_mse",
    "valid_latent_nmse",
    "valid_aux_acc",
    "valid_online_var",
    "valid_target_var",
    "valid_online_pr",
    "valid_target_pr",
]


def _plot(rows: list[dict], best_raw: int, path: Path, title: str) -> None:
    from matplotlib.figure import Figure

    epochs = [r["epoch"] for r in rows]
    fig = Figure(figsize=(11, 3.2), layout="constrained")
    axes = fig.subplots(1, 3)
    axes[0].plot(epochs, [r["valid_loss"] for r in rows], color="C0", label="raw valid loss")
    axes[0].axvline(best_raw, color="k", ls=":", label=f"raw-loss best (epoch {best_raw})")
    axes[0].set(xlabel="epoch", title="validation error")
    twin = axes[0].twinx()
    twin.plot(epochs, [r["epoch_nmse"] for r in rows], color="C1", label="latent MSE / target var")
    twin.set_ylabel("latent MSE / target variance", color="C1")
    axes[0].legend(fontsize=7, loc="upper left")
    twin.legend(fontsize=7, loc="upper right")
    axes[1].plot(epochs, [r["valid_online_pr"] for r in rows], label="online")
    axes[1].plot(epochs, [r["valid_target_pr"] for r in rows], label="EMA target")
    axes[1].set(xlabel="epoch", title="participation ratio (1 = collapsed)")
    axes[1].legend(fontsize=7)
    axes[2].plot(epochs, [r["valid_aux_acc"] for r in rows], label="aux accuracy")
    axes[2].axhline(0.5, color="grey", ls="--", label="chance")
    axes[2].set(xlabel="epoch", title="validation aux accuracy")
    axes[2].legend(fontsize=7)
    fig.suptitle(title, fontsize=9)
    fig.savefig(path, dpi=110)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--backbone", default="EEGNet")
    parser.add_argument("--epochs", type=int, default=30)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--subjects", type=int, nargs="+", default=None)
    parser.add_argument("--out", default="benchmarks/results")
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    X, y, meta = load_bciciv2b(subjects=args.subjects, sessions=["01T", "02T", "03T"])
    prep = make_preprocessing(250.0)
    pre = TLPPretrainer(
        args.backbone,
        sfreq=250,
        max_epochs=args.epochs,
        patience=None,
        random_state=args.seed,
        verbose=0,
    )
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        pre.fit(prep.fit_transform(X), y)
    seconds = time.perf_counter() - t0
    rows = [{"epoch": int(h["epoch"]), **{c: float(h[c]) for c in COLUMNS}} for h in pre.history_]
    for r in rows:  # a ratio of epoch means: per-batch ratios overweight low-variance batches
        r["epoch_nmse"] = r["valid_latent_mse"] / r["valid_target_var"]
    valid = np.array([r["valid_loss"] for r in rows])
    # What EarlyStopping(valid_loss, load_best) would restore with patience >= epochs.
    best_raw = int(np.argmin(valid)) + 1
    best_nmse = int(np.argmin([r["epoch_nmse"] for r in rows])) + 1
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    stem = out / f"stage1_curves_2b_{args.backbone.lower()}"
    command = (
        f"python benchmarks/stage1_curves_2b.py --backbone {args.backbone} "
        f"--epochs {args.epochs} --seed {args.seed}"
    )
    summary = {
        "command": command,
        "backbone": args.backbone,
        "n_train_trials": int(len(y)),
        "seconds": seconds,
        "best_epoch_raw_loss": best_raw,
        "best_epoch_latent_nmse": best_nmse,
        "epochs": rows,
    }
    stem.with_suffix(".json").write_text(json.dumps(summary, indent=2))
    header = "| epoch | " + " | ".join([*COLUMNS, "epoch_nmse"]) + " |"
    lines = [
        f"# Stage 1 curves, pooled BCI IV-2b 01T–03T, {args.backbone}",
        "",
        f"`{command}`; early stopping off, {args.threads} torch thread(s), CPU, "
        f"{seconds / 60:.1f} min. Validation = 20 % of the training trials, by event.",
        "",
        f"- Early stopping on the raw validation loss would restore epoch **{best_raw}**.",
        "- The scale-free latent error (valid latent MSE / valid target variance, "
        f"`epoch_nmse`) is lowest at epoch **{best_nmse}**.",
        "",
        header,
        "|---|" + "---|" * (len(COLUMNS) + 1),
    ]
    lines += [
        f"| {r['epoch']} | " + " | ".join(f"{r[c]:.4g}" for c in [*COLUMNS, "epoch_nmse"]) + " |"
        for r in rows
    ]
    stem.with_suffix(".md").write_text("\n".join(lines) + "\n")
    _plot(rows, best_raw, stem.with_suffix(".png"), f"{args.backbone}: {command}")
    print("\n".join(lines[:7]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
