"""Both stages' learning curves of one benchmark run on pooled BCI IV-2b.

Fits the benchmark's own Pipeline (:func:`skeegvid.evaluation.grid.make_estimator`,
the budget's epochs, patience and learning rates) on the training sessions
(01T–03T) of ``--subjects`` and writes, per epoch and stage, every term the
histories record (training and validation CE and accuracy in Stage 2;
selection score, loss terms and aux accuracy in Stage 1), the epoch each stage
restored, and the window and trial accuracy on the evaluation sessions. It
answers "why did this run restore its first epoch?" without rerunning the
grid. Writes ``stage2_curves_2b_<model>_<arm>_s<seed>.{json,md,png}``::

    python benchmarks/stage2_curves_2b.py --model eegvid --pretrain yes --seed 2 --subjects 1 2 3
"""

from __future__ import annotations

import argparse
import json
import time
import warnings
from pathlib import Path

import numpy as np
import torch

from skeegvid.datasets import BCIIV2bLocal
from skeegvid.evaluation.data import load_dataset, split_sessions
from skeegvid.evaluation.grid import BUDGETS, NETWORKS, make_estimator

#: Per-epoch keys worth plotting, per stage (those a history lacks are skipped).
STAGE1_KEYS = ["train_loss", "valid_loss", "valid_selection", "train_cls", "valid_cls",
               "valid_aux_acc", "valid_latent_nmse"]  # fmt: skip
STAGE2_KEYS = ["train_ce", "valid_ce", "train_acc", "valid_acc", "train_keep"]


def _curves(history, keys) -> dict[str, list[float | None]]:
    """The per-epoch values of ``keys`` present in a skorch history."""
    present = [k for k in keys if k in history[0]]
    return {
        k: [float(row[k]) if row.get(k) is not None else None for row in history] for k in present
    }


def _plot(result: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    stages = [s for s in ("stage1", "stage2") if s in result]
    fig, axes = plt.subplots(2, len(stages), figsize=(5.5 * len(stages), 6), squeeze=False)
    for col, stage in enumerate(stages):
        curves, best = result[stage]["curves"], result[stage]["selected_epoch"]
        epochs = np.arange(1, result[stage]["n_epochs"] + 1)
        loss_keys = [k for k in curves if not k.endswith("acc")]
        acc_keys = [k for k in curves if k.endswith("acc")]
        for row, keys in enumerate((loss_keys, acc_keys)):
            ax = axes[row, col]
            for key in keys:
                ax.plot(epochs, [np.nan if v is None else v for v in curves[key]], label=key)
            ax.axvline(best, color="k", ls="--", lw=1, label=f"restored epoch {best}")
            ax.set_xlabel("epoch")
            ax.set_title(f"{stage}: {'losses' if row == 0 else 'accuracies'}")
            ax.legend(fontsize=7)
    fig.suptitle(
        f"{result['model']} pretrain={result['pretrain']} seed {result['seed']}, "
        f"subjects {result['subjects']}, budget {result['budget']}: "
        f"test window {100 * result['test_window_accuracy']:.1f} %"
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _markdown(result: dict) -> str:
    lines = [
        f"# Learning curves: {result['model']}, pretrain={result['pretrain']}, "
        f"seed {result['seed']}, subjects {result['subjects']}, budget {result['budget']}",
        "",
        f"Command: `{result['command']}`",
        "",
        f"Test (evaluation sessions): window {100 * result['test_window_accuracy']:.2f} %, "
        f"trial {100 * result['test_trial_accuracy']:.2f} %. Fit {result['fit_time_s']:.0f} s.",
        "",
    ]
    for stage in ("stage1", "stage2"):
        if stage not in result:
            continue
        curves = result[stage]["curves"]
        lines += [
            f"## {stage}: {result[stage]['n_epochs']} epochs, restored epoch "
            f"{result[stage]['selected_epoch']} (*)",
            "",
            "| epoch | " + " | ".join(curves) + " |",
            "|---" * (len(curves) + 1) + "|",
        ]
        for i in range(result[stage]["n_epochs"]):
            mark = " (*)" if i + 1 == result[stage]["selected_epoch"] else ""
            cells = ["–" if c[i] is None else f"{c[i]:.4f}" for c in curves.values()]
            lines.append(f"| {i + 1}{mark} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def main(argv=None) -> Path:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", default="eegvid", choices=sorted(NETWORKS))
    parser.add_argument("--pretrain", default="yes", choices=["yes", "no"])
    parser.add_argument("--budget", default="quick", choices=sorted(BUDGETS))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--subjects", type=int, nargs="+", default=None, help="default: all nine")
    parser.add_argument("--max-epochs", type=int, default=None, help="override the budget's")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--data", default=None, help="BCI IV-2b folder (default: SKEEGVID_DATA)")
    parser.add_argument("--out", default="benchmarks/results")
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    warnings.filterwarnings("ignore", category=FutureWarning)

    dataset = BCIIV2bLocal(path=args.data)
    X, y, metadata, _ = load_dataset(dataset, subjects=args.subjects)
    train = split_sessions(metadata, dataset)
    est = make_estimator(
        args.model,
        pretrain=args.pretrain == "yes",
        seed=args.seed,
        sfreq=250.0,
        budget=args.budget,
        max_epochs=args.max_epochs,
    )
    start = time.perf_counter()
    est.fit(X[train], y[train])
    fit_time = time.perf_counter() - start
    clf = est[-1]
    # one model run for both levels; test labels are read only here, to score
    trial_pred, window_pred, window_trial = clf.predict_with_windows(est[:-1].transform(X[~train]))
    y_test = np.asarray(y[~train])
    result = {
        "command": "python benchmarks/stage2_curves_2b.py "
        + " ".join(f"--{k.replace('_', '-')} {v}" for k, v in vars(args).items()
                   if k not in ("data", "out", "subjects") and v is not None)
        + (f" --subjects {' '.join(map(str, args.subjects))}" if args.subjects else ""),
        "model": args.model,
        "pretrain": args.pretrain,
        "seed": args.seed,
        "budget": args.budget,
        "subjects": args.subjects or "all",
        "fit_time_s": fit_time,
        "test_window_accuracy": float(np.mean(window_pred == y_test[window_trial])),
        "test_trial_accuracy": float(np.mean(trial_pred == y_test)),
        "stage2": {
            "n_epochs": clf.n_epochs_,
            "selected_epoch": clf.selected_epoch_,
            "curves": _curves(clf.history_, STAGE2_KEYS),
        },
    }  # fmt: skip
    if clf.pretrainer_ is not None:
        pre = clf.pretrainer_
        result["stage1"] = {
            "n_epochs": pre.n_epochs_,
            "selected_epoch": pre.selected_epoch_,
            "curves": _curves(pre.history_, STAGE1_KEYS),
        }
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    stem = out / f"stage2_curves_2b_{args.model}_{args.pretrain}_s{args.seed}"
    stem.with_suffix(".json").write_text(json.dumps(result, indent=1))
    stem.with_suffix(".md").write_text(_markdown(result))
    _plot(result, stem.with_suffix(".png"))
    print(_markdown(result))
    return stem


if __name__ == "__main__":
    main()
