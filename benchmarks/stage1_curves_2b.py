"""Stage 1 learning curves on pooled BCI IV-2b: loss, selection score, collapse, probe.

Fits ``TLPPretrainer`` on the pooled training sessions (01T–03T of all nine
subjects, ``make_preprocessing`` first) with early stopping OFF, so every
epoch is seen, and writes per epoch: the raw validation loss, the selection
score ``valid_selection`` (what early stopping watches by default), the
scale-free latent error, the validation aux accuracy, the variance and
participation ratio of the online and target latents, and a linear probe: a
logistic regression fitted on the online latents of 3,000 training windows,
scored on every validation window. It marks the epoch each rule would
restore. ``--objective study`` is the study's objective and rule (raw
targets, no anti-collapse terms, raw loss); ``new`` is the library's
default. Writes ``stage1_curves_2b_<backbone>[_study].{json,md,png}``::

    python benchmarks/stage1_curves_2b.py --backbone EEGNet --epochs 30
    python benchmarks/stage1_curves_2b.py --backbone EEGNet --epochs 30 --objective study
"""

from __future__ import annotations

import argparse
import json
import time
import warnings
from pathlib import Path

import numpy as np
import torch
from skorch.callbacks import Callback

from skeegvid import TLPPretrainer, make_preprocessing
from skeegvid.datasets import load_bciciv2b

#: The study's objective and checkpoint rule, as TLPPretrainer parameters.
STUDY = {"target_norm": None, "lambda_var": 0.0, "lambda_cov": 0.0, "selection": "loss"}
COLUMNS = [
    "valid_loss",
    "valid_selection",
    "valid_probe_acc",
    "valid_latent_mse",
    "valid_latent_nmse",
    "valid_aux_acc",
    "valid_online_var",
    "valid_target_var",
    "valid_online_pr",
    "valid_target_pr",
]


class LinearProbe(Callback):
    """After each epoch: logistic regression on online latents, train -> validation windows."""

    def __init__(self, n_train_windows: int = 3000, seed: int = 0):
        self.n_train_windows = n_train_windows
        self.seed = seed

    def _latents(self, net, dataset):
        windows, labels = [], []
        for event in dataset.events:
            start, count = dataset.offsets[event], dataset.n_windows[event]
            windows.append(dataset.windows[start : start + count])
            labels.append(np.full(count, int(dataset.labels[event])))
        windows = torch.cat([torch.as_tensor(w) for w in windows])
        encoder = net.module_.encoder
        was_training = encoder.training
        encoder.eval()
        with torch.no_grad():
            out = torch.cat([encoder(chunk) for chunk in windows.split(512)])
        encoder.train(was_training)
        return out.numpy(), np.concatenate(labels)

    def on_epoch_end(self, net, dataset_train=None, dataset_valid=None, **kwargs):
        from sklearn.linear_model import LogisticRegression
        from sklearn.pipeline import make_pipeline
        from sklearn.preprocessing import StandardScaler

        z_train, y_train = self._latents(net, dataset_train)
        rng = np.random.default_rng(self.seed)
        keep = rng.permutation(len(y_train))[: self.n_train_windows]
        z_valid, y_valid = self._latents(net, dataset_valid)
        probe = make_pipeline(StandardScaler(), LogisticRegression(max_iter=500))
        probe.fit(z_train[keep], y_train[keep])
        net.history.record("valid_probe_acc", float(probe.score(z_valid, y_valid)))


def _plot(rows: list[dict], best_raw: int, best_selection: int, path: Path, title: str) -> None:
    from matplotlib.figure import Figure

    epochs = [r["epoch"] for r in rows]
    fig = Figure(figsize=(11, 3.2), layout="constrained")
    axes = fig.subplots(1, 3)
    axes[0].plot(epochs, [r["valid_loss"] for r in rows], color="C0", label="raw valid loss")
    axes[0].plot(epochs, [r["valid_selection"] for r in rows], color="C2", label="selection score")
    axes[0].axvline(best_raw, color="C0", ls=":", label=f"raw-loss best (epoch {best_raw})")
    axes[0].axvline(
        best_selection, color="C2", ls="--", label=f"score best (epoch {best_selection})"
    )
    axes[0].set(xlabel="epoch", title="validation error (log scale)", yscale="log")
    axes[0].legend(fontsize=7)
    axes[1].plot(epochs, [r["valid_online_pr"] for r in rows], label="online")
    axes[1].plot(epochs, [r["valid_target_pr"] for r in rows], label="EMA target")
    axes[1].set(xlabel="epoch", title="participation ratio (1 = collapsed)")
    axes[1].legend(fontsize=7)
    axes[2].plot(epochs, [r["valid_aux_acc"] for r in rows], label="aux accuracy")
    axes[2].plot(epochs, [r["valid_probe_acc"] for r in rows], label="linear probe")
    axes[2].axhline(0.5, color="grey", ls="--", label="chance")
    for epoch, color in [(best_raw, "C0"), (best_selection, "C2")]:
        axes[2].axvline(epoch, color=color, ls=":" if color == "C0" else "--")
    axes[2].set(xlabel="epoch", title="validation accuracy")
    axes[2].legend(fontsize=7)
    fig.suptitle(title, fontsize=9)
    fig.savefig(path, dpi=110)


def replot(json_path: Path) -> Path:
    """Redraw a curves figure from its JSON (no training)."""
    summary = json.loads(Path(json_path).read_text())
    path = Path(json_path).with_suffix(".png")
    _plot(
        summary["epochs"],
        summary["best_epoch_raw_loss"],
        summary["best_epoch_selection"],
        path,
        f"{summary['backbone']}: {summary['command']}",
    )
    return path


def _norm(value: str):
    return None if value == "none" else value


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--backbone", default="EEGNet")
    parser.add_argument("--epochs", type=int, default=30)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--subjects", type=int, nargs="+", default=None)
    parser.add_argument("--objective", default="new", choices=["new", "study"])
    parser.add_argument("--lr", type=float, default=1e-3, help="Stage 1 lr (the cpu budget's)")
    parser.add_argument("--lambda-var", type=float, default=None, help="override (new objective)")
    parser.add_argument("--lambda-cov", type=float, default=None, help="override (new objective)")
    parser.add_argument("--target-norm", default=None, choices=["layer", "none"])
    parser.add_argument("--tag", default="", help="suffix of the output files")
    parser.add_argument("--out", default="benchmarks/results")
    parser.add_argument("--replot", default=None, help="redraw the figure of this JSON and stop")
    args = parser.parse_args(argv)
    if args.replot:
        print(replot(Path(args.replot)))
        return 0
    torch.set_num_threads(args.threads)
    X, y, meta = load_bciciv2b(subjects=args.subjects, sessions=["01T", "02T", "03T"])
    prep = make_preprocessing(250.0)
    pre = TLPPretrainer(
        args.backbone,
        sfreq=250,
        max_epochs=args.epochs,
        lr=args.lr,
        patience=None,
        random_state=args.seed,
        verbose=0,
        callbacks=[LinearProbe(seed=args.seed)],
        **(STUDY if args.objective == "study" else {}),
        **({} if args.lambda_var is None else {"lambda_var": args.lambda_var}),
        **({} if args.lambda_cov is None else {"lambda_cov": args.lambda_cov}),
        **({} if args.target_norm is None else {"target_norm": _norm(args.target_norm)}),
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
    best_selection = int(np.nanargmin([r["valid_selection"] for r in rows])) + 1
    restored = best_raw if args.objective == "study" else best_selection
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    suffix = "_study" if args.objective == "study" else ""
    stem = out / f"stage1_curves_2b_{args.backbone.lower()}{suffix}{args.tag}"
    command = (
        f"python benchmarks/stage1_curves_2b.py --backbone {args.backbone} "
        f"--epochs {args.epochs} --seed {args.seed} --objective {args.objective} --lr {args.lr:g}"
        + ("" if args.lambda_var is None else f" --lambda-var {args.lambda_var:g}")
        + ("" if args.lambda_cov is None else f" --lambda-cov {args.lambda_cov:g}")
        + ("" if args.target_norm is None else f" --target-norm {args.target_norm}")
        + (f" --tag {args.tag}" if args.tag else "")
    )
    summary = {
        "command": command,
        "backbone": args.backbone,
        "n_train_trials": int(len(y)),
        "seconds": seconds,
        "best_epoch_raw_loss": best_raw,
        "best_epoch_latent_nmse": best_nmse,
        "best_epoch_selection": best_selection,
        "objective": args.objective,
        "params": {
            k: v
            for k, v in pre.get_params().items()
            if k.startswith(("lambda", "target", "selection", "heads", "lr"))
        },
        "restored_epoch": restored,
        "probe_acc_at_restored": rows[restored - 1]["valid_probe_acc"],
        "epochs": rows,
    }
    stem.with_suffix(".json").write_text(json.dumps(summary, indent=2))
    header = "| epoch | " + " | ".join([*COLUMNS, "epoch_nmse"]) + " |"
    lines = [
        f"# Stage 1 curves, pooled BCI IV-2b 01T–03T, {args.backbone}, objective {args.objective}",
        "",
        f"`{command}`; early stopping off, {args.threads} torch thread(s), CPU, "
        f"{seconds / 60:.1f} min. Validation = 20 % of the training trials, by event. "
        "`valid_probe_acc`: logistic regression on online latents of 3,000 training windows, "
        "scored on all validation windows.",
        "",
        f"- This objective's rule restores epoch **{restored}** (probe accuracy "
        f"{rows[restored - 1]['valid_probe_acc']:.3f}, online PR "
        f"{rows[restored - 1]['valid_online_pr']:.2f}).",
        f"- Early stopping on the raw validation loss would restore epoch **{best_raw}**; "
        f"on the selection score, epoch **{best_selection}**.",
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
    _plot(rows, best_raw, best_selection, stem.with_suffix(".png"), f"{args.backbone}: {command}")
    print("\n".join(lines[:7]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
