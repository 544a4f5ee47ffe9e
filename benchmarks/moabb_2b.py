"""TLP pipelines vs their plain backbones vs classical pipelines through MOABB.

Runs MOABB's ``WithinSessionEvaluation`` (5-fold inside each session) and
``CrossSessionEvaluation`` (leave one session out) on the local BCI IV-2b
dataset (:class:`skeegvid.datasets.BCIIV2bLocal`), trial level, scoring
ROC-AUC and accuracy. Pipelines (all with skeegvid's preprocessing inside,
fitted on each training fold only):

- ``TLP-<backbone>``: ``EEGVIDClassifier(<backbone>, pretrain=True)``;
- ``<backbone>``: the same with ``pretrain=False`` (its matched plain baseline);
- ``TS+LR`` and ``CSP+LDA``: :mod:`skeegvid.baselines` (8–30 Hz).

These are MOABB's protocols (the study's pooled / T->E protocols are
``skeegvid benchmark``); the numbers compare with MOABB's published
benchmark table (FIELD_NOTES: BNCI2014_004 within-session ROC-AUC, TS+LR 80.09,
CSP+LDA 80.10, EEGNet_8_2 69.50), not with SPEC §11.

Usage::

    python benchmarks/moabb_2b.py --smoke            # subject 1, 1 epoch, minutes
    python benchmarks/moabb_2b.py --budget quick     # 9 subjects (many hours on 2 CPUs)

MOABB's cache and results go to ``<out>/moabb`` (never the home folder);
``moabb_2b.csv`` and ``moabb_2b.md`` summarise them.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
import warnings
from pathlib import Path

HERE = Path(__file__).resolve().parent


def _redirect_home(folder: Path) -> None:
    """MNE and MOABB write config and results under home unless told otherwise."""
    for var, sub in [
        ("MNE_HOME", "mne"),
        ("MNE_DATA", "mne_data"),
        ("MOABB_RESULTS", "moabb_results"),
        ("MPLCONFIGDIR", "mpl"),
        ("_MNE_FAKE_HOME_DIR", "home"),
    ]:
        path = folder / sub
        path.mkdir(parents=True, exist_ok=True)
        os.environ.setdefault(var, str(path))


def build_pipelines(models, budget, max_epochs, patience, device, anchors=True) -> dict:
    from skeegvid.evaluation.baselines import make_csp_lda, make_ts_lr
    from skeegvid.evaluation.runner import make_estimator

    pipes = {}
    for model in models:
        for pretrain in (True, False):
            name = f"TLP-{model}" if pretrain else model
            pipes[name] = make_estimator(
                model,
                pretrain=pretrain,
                seed=0,
                sfreq=250.0,
                budget=budget,
                device=device,
                max_epochs=max_epochs,
                patience=patience,
            )
    if anchors:
        pipes["TS+LR"] = make_ts_lr(250.0)
        pipes["CSP+LDA"] = make_csp_lda(250.0)
    return pipes


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--models", default="eegnet", help="backbones, e.g. eegnet,deep4,eegvid")
    parser.add_argument("--subjects", default=None, help="e.g. 1-9 (default all)")
    parser.add_argument("--evaluations", default="within,cross")
    parser.add_argument("--budget", default="quick", choices=["quick", "paper"])
    parser.add_argument("--max-epochs", type=int, default=None)
    parser.add_argument("--patience", type=int, default=None)
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--data", default=None, help="data folder (default SKEEGVID_DATA)")
    parser.add_argument(
        "--smoke", action="store_true", help="subject 1, 1 epoch, 2-fold within-session"
    )
    parser.add_argument("--out", default=str(HERE / "results"))
    args = parser.parse_args(argv)
    out = Path(args.out)
    _redirect_home(out / "moabb")
    warnings.filterwarnings("ignore")

    import pandas as pd
    from moabb.evaluations import CrossSessionEvaluation, WithinSessionEvaluation

    from skeegvid.datasets import BCIIV2bLocal, make_moabb_paradigm
    from skeegvid.evaluation.runner import _parse_ints, _parse_list

    dataset = BCIIV2bLocal(path=args.data)
    subjects = _parse_ints(args.subjects)
    if args.smoke:
        subjects, args.max_epochs, args.patience = [1], 1, 1
    if subjects:
        dataset.subject_list = subjects
    paradigm = make_moabb_paradigm(dataset, scorer=["roc_auc", "accuracy"])
    pipes = build_pipelines(
        _parse_list(args.models), args.budget, args.max_epochs, args.patience, args.device
    )
    classes = {"within": WithinSessionEvaluation, "cross": CrossSessionEvaluation}
    frames = []
    for key in _parse_list(args.evaluations):
        kwargs = {"n_splits": 2} if (args.smoke and key == "within") else {}
        evaluation = classes[key](
            paradigm=paradigm,
            datasets=[dataset],
            overwrite=True,
            hdf5_path=str(out / "moabb"),
            suffix="skeegvid",
            random_state=0,
            **kwargs,
        )
        start = time.perf_counter()
        res = evaluation.process(pipes)
        print(f"{classes[key].__name__}: {time.perf_counter() - start:.0f} s", flush=True)
        frames.append(res.assign(evaluation=classes[key].__name__))
    results = pd.concat(frames, ignore_index=True)
    suffix = "_smoke" if args.smoke else ""
    results.to_csv(out / f"moabb_2b{suffix}.csv", index=False)

    score_cols = [c for c in results.columns if c.startswith("score_")] or ["score"]
    summary = results.groupby(["evaluation", "pipeline"])[score_cols].agg(["mean", "std"])
    lines = [
        "# MOABB evaluations on BCI IV-2b (trial level)",
        "",
        f"Command: `python benchmarks/moabb_2b.py {' '.join(sys.argv[1:])}`  ",
        f"Machine: {platform.platform()}, {os.cpu_count()} CPUs  ",
        f"Subjects: {sorted(dataset.subject_list)}; budget {args.budget} "
        f"(max_epochs {args.max_epochs or 'budget'}, patience {args.patience or 'budget'})",
        "",
        "Mean ± sd over subjects x sessions (x folds for within-session), in %:",
        "",
        "| evaluation | pipeline | " + " | ".join(score_cols) + " |",
        "|---|---|" + "---|" * len(score_cols),
    ]
    for (ev, pipe), row in summary.iterrows():
        cells = [f"{100 * row[(c, 'mean')]:.2f} ± {100 * row[(c, 'std')]:.2f}" for c in score_cols]
        lines.append(f"| {ev} | {pipe} | " + " | ".join(cells) + " |")
    (out / f"moabb_2b{suffix}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
