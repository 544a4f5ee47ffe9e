"""Why did TLP-EEGNet with 10 % of the 2b labels end at chance at seed 0 (issue 13)?

The pooled run (``skeegvid benchmark --label-fraction 0.1 --seeds 0 --budget
cpu``) scored 49.3 % of windows, its Stage 2 restoring epoch 4 of 14, while
the plain EEGNet on the same labelled trials scored 64.7 % and seed 1 of TLP
62.1 %. This script refits that run's Stage 1 once, exactly as the benchmark
does (same Pipeline, same labelled subset, same seed), then asks:

1. does Stage 2 from the fitted Stage 1 reproduce the collapse (same seed)?
2. are Stage 1's embeddings informative (a logistic-regression probe on the
   labelled training trials, scored on the evaluation sessions)?
3. does Stage 2 escape with a smaller learning rate, a longer patience, or a
   different Stage 2 seed?

Writes ``benchmarks/results/label_scarcity_collapse_2b.{json,md}``: the test
accuracy of each Stage 2 variant, Stage 2's per-epoch train/valid loss and
accuracy, and Stage 1's per-epoch diagnostics (participation ratio, aux
accuracy, the selection criterion).

    OMP_NUM_THREADS=1 python benchmarks/label_scarcity_collapse_2b.py [--fraction 0.1] [--seed 0]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

OUT = ROOT / "benchmarks" / "results"


def _history(history) -> dict:
    """Every per-epoch number of a skorch History (losses, terms, diagnostics), as lists."""
    keys = [
        k
        for k, v in history[0].items()
        if isinstance(v, (int, float, np.floating)) and not isinstance(v, bool)
    ]
    return {k: [float(row[k]) if k in row else None for row in history] for k in keys}


def _accuracy(est, X, y) -> dict:
    from skeegvid.evaluation.fitting import _predict

    trial, window, index = _predict(est, X)
    return {
        "window_accuracy": float(np.mean(window == y[index])),
        "trial_accuracy": float(np.mean(trial == y)),
    }


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--fraction", type=float, default=0.1)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--data", default=None, help="default: SKEEGVID_DATA or ../shared/data")
    parser.add_argument("--max-epochs", type=int, default=None, help="a smoke test's cap")
    parser.add_argument("--out", default=str(OUT))
    parser.add_argument("--report-only", action="store_true", help="rewrite the .md")
    args = parser.parse_args(argv)
    if args.report_only:
        result = json.loads((Path(args.out) / "label_scarcity_collapse_2b.json").read_text())
        write_markdown(result, Path(args.out))
        return

    import torch
    from sklearn.base import clone
    from sklearn.linear_model import LogisticRegression
    from sklearn.pipeline import make_pipeline as sk_pipeline
    from sklearn.preprocessing import StandardScaler

    from skeegvid.evaluation.data import _resolve_dataset, _subset, load_dataset, split_sessions
    from skeegvid.evaluation.grid import make_estimator
    from skeegvid.evaluation.semisupervised import fit_set
    from skeegvid.labels import unlabeled_mask

    torch.set_num_threads(1)
    data, _name, sfreq, grid = _resolve_dataset("bciciv2b", args.data, None)
    X, y, meta, _ = load_dataset(data, None)
    train = split_sessions(meta, data, None)
    test = ~train
    X_fit, y_fit = fit_set(
        X,
        y,
        train,
        test,
        groups=meta["subject"].to_numpy(),
        stage1_data="train",
        label_fraction=args.fraction,
        seed=args.seed,
    )
    X_test, y_test = _subset(X, test), y[test]
    labelled = ~unlabeled_mask(y_fit)
    print(f"{int(labelled.sum())} labelled of {len(y_fit)} training trials", flush=True)

    def estimator(**classifier_params):
        est = make_estimator(
            "eegnet",
            pretrain=True,
            seed=args.seed,
            sfreq=sfreq,
            budget="cpu",
            grid_shape=grid,
            max_epochs=args.max_epochs,
        )
        return est.set_params(**{f"classifier__{k}": v for k, v in classifier_params.items()})

    result: dict = {"fraction": args.fraction, "seed": args.seed, "variants": {}}
    start = time.perf_counter()
    reference = estimator().fit(X_fit, y_fit)
    result["fit_seconds"] = time.perf_counter() - start
    classifier = reference[-1]
    pretrainer = classifier.pretrainer_
    result["stage1"] = {
        "epochs": int(pretrainer.n_epochs_),
        "selected_epoch": int(pretrainer.selected_epoch_),
        "history": _history(pretrainer.history_),
    }

    def record(name, est):
        result["variants"][name] = {
            **_accuracy(est, X_test, y_test),
            "stage2_epochs": int(est[-1].n_epochs_),
            "stage2_selected_epoch": int(est[-1].selected_epoch_),
            "history": _history(est[-1].history_),
        }
        print(
            name, {k: v for k, v in result["variants"][name].items() if k != "history"}, flush=True
        )

    record("benchmark run (Stage 1 + Stage 2)", reference)

    # A probe on Stage 1's embeddings: the preprocessing steps, then pretrainer.transform.
    features = reference[:-1]
    Z_train = pretrainer.transform(features.transform(_subset(X_fit, np.flatnonzero(labelled))))
    Z_test = pretrainer.transform(features.transform(X_test))
    probe = sk_pipeline(StandardScaler(), LogisticRegression(max_iter=2000))
    probe.fit(Z_train, y_fit[labelled])
    result["probe_trial_accuracy"] = float(probe.score(Z_test, y_test))
    print("probe trial accuracy", result["probe_trial_accuracy"], flush=True)

    # Stage 2 variants over the same fitted Stage 1 (pretrain= a fitted pretrainer).
    variants = {
        "Stage 2 again (same seed)": {},
        "Stage 2 lr 1e-4": {"lr": 1e-4},
        "Stage 2 patience 30": {"patience": 30},
        "Stage 2 seed 1": {"random_state": 1},
    }
    for name, params in variants.items():
        est = clone(estimator(**params))
        est.set_params(classifier__pretrain=pretrainer)
        record(name, est.fit(X_fit, y_fit))

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "label_scarcity_collapse_2b.json").write_text(json.dumps(result, indent=1))
    result["n_labelled"], result["n_train"] = int(labelled.sum()), len(y_fit)
    (out / "label_scarcity_collapse_2b.json").write_text(json.dumps(result, indent=1))
    write_markdown(result, out)


def write_markdown(result: dict, out: Path) -> None:
    """``label_scarcity_collapse_2b.md`` from the result (also ``--report-only``)."""
    stage1 = result["stage1"]
    at = stage1["selected_epoch"] - 1  # History rows are epochs 1..n
    h1 = stage1["history"]
    lines = [
        "# TLP-EEGNet with few labels: Stage 2 from one fitted Stage 1",
        "",
        f"Command: `OMP_NUM_THREADS=1 python benchmarks/label_scarcity_collapse_2b.py "
        f"--fraction {result['fraction']} --seed {result['seed']}`. Pooled 2b, budget cpu, "
        f"{result['n_labelled']} labelled of {result['n_train']} training trials.",
        "",
        f"Stage 1: {stage1['epochs']} epochs, epoch {stage1['selected_epoch']} restored; there "
        f"the intent head's validation accuracy was {h1['valid_aux_acc'][at]:.3f} and its "
        f"training CE {h1['train_cls'][at]:.3f} (ln 2 = 0.693 is chance), the online latents' "
        f"participation ratio {h1['valid_online_pr'][at]:.2f}. A logistic-regression probe on "
        f"Stage 1's trial embeddings (fitted on the labelled trials) scores "
        f"{100 * result['probe_trial_accuracy']:.2f} % of the test trials.",
        "",
        "| Stage 2 | window % | trial % | epochs (restored) |",
        "|---|---|---|---|",
    ]
    for name, v in result["variants"].items():
        lines.append(
            f"| {name} | {100 * v['window_accuracy']:.2f} | {100 * v['trial_accuracy']:.2f} | "
            f"{v['stage2_epochs']} ({v['stage2_selected_epoch']}) |"
        )
    lines += ["", "Stage 2 validation loss per epoch (first 30):", ""]
    for name, v in result["variants"].items():
        losses = ", ".join(f"{x:.3f}" for x in v["history"]["valid_loss"][:30])
        lines.append(f"- {name}: {losses}")
    (out / "label_scarcity_collapse_2b.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
