"""The benchmark runner and report behind ``skeegvid benchmark`` (SPEC §9–§11).

:func:`run_benchmark` runs the grid models x Stage 1 {yes, no} x seeds (x
``lambda_cls`` x predictor for the ablations) under one protocol, plus the
classical anchors, and appends each run's rows to ``<out>/results.csv`` as
soon as it ends (``results.json`` mirrors it). A run whose key is already in
the file is skipped, so an interrupted benchmark resumes where it stopped.

Run key: ``(dataset, protocol, model, pretrain, seed, lambda_cls, predictor,
fold, budget)``; ``fold`` is ``"all"`` for the pooled protocol and the
subject (the held-out one for LOSO) otherwise, so within-subject and LOSO
resume per subject.

Budgets (SPEC §10 is ``"paper"``):

=========  ==========  ========  =============  ===============================
budget     max_epochs  patience  default seeds  meant for
=========  ==========  ========  =============  ===============================
quick      30          10        0, 1, 2        a 2-core CPU (hours, not days)
paper      10,000      100       0 .. 4         the study's policy, on a GPU
=========  ==========  ========  =============  ===============================

Both stages use the budget's cap and patience; early stopping watches the
validation loss on 20 % of the TRAINING events and restores the best epoch.

:func:`make_report` turns a results file into ``report.md`` (each number next
to the study's, SPEC §11; the paired Stage 1 change per backbone, per seed
and per subject, "k of n positive") and ``gains.png``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
import traceback
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import pandas as pd

from .protocols import (
    RESULT_COLUMNS,
    leave_one_subject_out,
    load_dataset,
    pooled_cross_session,
    within_subject,
)

__all__ = [
    "ANCHORS",
    "BUDGETS",
    "NETWORKS",
    "add_benchmark_parser",
    "make_estimator",
    "make_report",
    "run_benchmark",
    "run_benchmark_cli",
]

#: Benchmark model name -> backbone name accepted by the estimators.
NETWORKS = {
    "eegnet": "EEGNetv4",
    "deep4": "deep4",
    "conformer": "conformer",
    "shallow": "shallow",
    "eegvid": "eegvid",
}
#: Classical anchors: ``tsrl``/``csp`` fit whole trials (trial level only);
#: ``tsrl-win``/``csp-win`` fit every 1-s window as a trial (window and trial level).
ANCHORS = ("tsrl", "csp", "tsrl-win", "csp-win")
DEFAULT_MODELS = (*NETWORKS, *ANCHORS)

#: Training caps per budget.
BUDGETS = {
    "quick": {"max_epochs": 30, "patience": 10, "seeds": (0, 1, 2)},
    "paper": {"max_epochs": 10_000, "patience": 100, "seeds": (0, 1, 2, 3, 4)},
}
PROTOCOLS = {
    "pooled": pooled_cross_session,
    "within": within_subject,
    "loso": leave_one_subject_out,
}
KEY = [
    "dataset",
    "protocol",
    "model",
    "pretrain",
    "seed",
    "lambda_cls",
    "predictor",
    "fold",
    "budget",
]
EXTRA_COLUMNS = ["lambda_cls", "predictor", "fold", "budget", "max_epochs", "patience", "device"]
#: Placeholder of ``lambda_cls``/``predictor`` where they do not apply.
NA = "-"


# -- estimators ------------------------------------------------------------------------
def make_estimator(
    model: str,
    *,
    pretrain: bool,
    seed: int,
    sfreq: float,
    budget: str = "quick",
    device: str = "cpu",
    lambda_cls: float = 0.1,
    predictor: str = "rope",
    grid_shape=None,
    max_epochs: int | None = None,
    patience: int | None = None,
    verbose: int = 0,
    **params,
):
    """The Pipeline of one benchmark run (preprocessing inside, fitted on training data).

    Parameters
    ----------
    model : str
        A key of :data:`NETWORKS` or one of :data:`ANCHORS`.
    pretrain : bool
        Run Stage 1 (a :class:`~skeegvid.TLPPretrainer` with ``lambda_cls``
        and ``predictor``, reachable as
        ``classifier__pretrain__lambda_cls``) before Stage 2. Ignored by the
        anchors.
    seed : int
        ``random_state`` of both stages (split, initialisation, shuffling).
    sfreq : float
        Sampling rate; windows are 1 s (``sfreq`` samples).
    budget : {"quick", "paper"}
    device : str
    lambda_cls : float
    predictor : {"rope", "lstm", "gru", "transformer"}
    grid_shape : (int, int), optional
        Passed to :class:`~skeegvid.EEGVIDClassifier` (coordinate loss on).
    max_epochs, patience : int, optional
        Override the budget's.
    verbose : int
        skorch's epoch log.
    **params
        Extra parameters of :class:`~skeegvid.EEGVIDClassifier` (and of the
        pretrainer where it has them), e.g. ``batch_size``.

    Returns
    -------
    sklearn.pipeline.Pipeline
        Steps ``"preprocessing"`` and ``"classifier"``.
    """
    from sklearn.pipeline import Pipeline

    from .baselines import make_csp_lda, make_ts_lr

    window = int(round(sfreq))
    if model in ANCHORS:
        make = make_ts_lr if model.startswith("tsrl") else make_csp_lda
        return make(sfreq, window_size=window if model.endswith("-win") else None)
    if model not in NETWORKS:
        raise ValueError(f"Unknown model {model!r}; choose from {list(NETWORKS) + list(ANCHORS)}.")
    if budget not in BUDGETS:
        raise ValueError(f"budget must be one of {list(BUDGETS)}, got {budget!r}.")
    from .classifier import EEGVIDClassifier
    from .preprocessing import make_preprocessing
    from .pretrain import TLPPretrainer

    caps = {
        "max_epochs": int(max_epochs or BUDGETS[budget]["max_epochs"]),
        "patience": int(patience or BUDGETS[budget]["patience"]),
    }
    common = dict(
        sfreq=float(sfreq),
        window_size=window,
        device=device,
        random_state=seed,
        verbose=verbose,
        **caps,
    )
    stage1 = False
    if pretrain:
        shared = {k: v for k, v in params.items() if k in TLPPretrainer().get_params()}
        stage1 = TLPPretrainer(
            NETWORKS[model], lambda_cls=float(lambda_cls), predictor=predictor, **common, **shared
        )
    clf = EEGVIDClassifier(
        NETWORKS[model], pretrain=stage1, grid_shape=grid_shape, **common, **params
    )
    return Pipeline([("preprocessing", make_preprocessing(float(sfreq))), ("classifier", clf)])


# -- datasets ---------------------------------------------------------------------------
def _simulated(n_subjects: int = 3, n_days: int = 3, n_trials_per_day: int = 96):
    """Simulated VIG-48 recordings, days as sessions (``"0"`` ``"1"`` train, ``"2"`` tests)."""
    from sklearn.utils import Bunch

    from .datasets import simulate_vig48

    Xs, ys, metas = [], [], []
    for subject in range(1, n_subjects + 1):
        sim = simulate_vig48(
            n_days=n_days,
            n_trials_per_day=n_trials_per_day,
            fixed_duration=4.0,
            random_state=1000 + subject,
        )
        Xs.append(sim.X)
        ys.append(sim.y)
        metas.append(pd.DataFrame({"subject": subject, "session": sim.day.astype(str), "run": "0"}))
    return Bunch(
        X=np.concatenate(Xs),
        y=np.concatenate(ys),
        metadata=pd.concat(metas, ignore_index=True),
        name="sim",
        sfreq=sim.sfreq,
        grid_shape=sim.grid_shape,
    )


def _resolve_dataset(dataset, data_path=None, sfreq=None):
    """``(dataset for the protocols, name, sfreq, grid_shape)``."""
    if isinstance(dataset, str):
        if dataset == "bciciv2b":
            from .datasets import BCIIV2bLocal

            return BCIIV2bLocal(path=data_path), "bciciv2b", 250.0, None
        if dataset == "sim":
            sim = _simulated()
            return sim, "sim", sim.sfreq, sim.grid_shape
        raise ValueError(f"dataset must be 'bciciv2b' or 'sim' (or an object), got {dataset!r}.")
    grid = None
    if hasattr(dataset, "keys"):
        sfreq = sfreq or dataset.get("sfreq")
        grid = dataset.get("grid_shape")
        name = str(dataset.get("name", "arrays"))
    elif isinstance(dataset, tuple | list):
        name = str(dataset[3]) if len(dataset) == 4 else "arrays"
    else:
        name = str(getattr(dataset, "code", "dataset"))
        if name == "BCIIV2b-Local":
            name, sfreq = "bciciv2b", sfreq or 250.0
    if sfreq is None:
        raise ValueError(f"Pass sfreq for the dataset {name!r}.")
    return dataset, name, float(sfreq), grid


# -- results file ------------------------------------------------------------------------
def _fmt_lambda(value) -> str:
    return NA if value is None or value == NA else f"{float(value):g}"


def _read_results(path: Path) -> pd.DataFrame:
    if not path.is_file() or path.stat().st_size == 0:
        return pd.DataFrame(columns=[*RESULT_COLUMNS, *EXTRA_COLUMNS])
    # keep_default_na=False: "n/a" (the anchors' pretrain label) must stay a string.
    return pd.read_csv(
        path,
        dtype={"subject": str, "fold": str, "lambda_cls": str, "predictor": str, "pretrain": str},
        keep_default_na=False,
        na_values=[""],
    )


def _done_keys(frame: pd.DataFrame) -> set[tuple[str, ...]]:
    if frame.empty:
        return set()
    return {tuple(str(v) for v in row) for row in frame[KEY].itertuples(index=False)}


def _append(path: Path, rows: pd.DataFrame) -> None:
    columns = [*RESULT_COLUMNS, *EXTRA_COLUMNS]
    rows = rows.reindex(columns=columns)
    new = not path.is_file() or path.stat().st_size == 0
    rows.to_csv(path, mode="a", header=new, index=False)
    everything = _read_results(path)
    everything.to_json(path.with_suffix(".json"), orient="records", indent=1)


def _parse_ints(text) -> list[int] | None:
    """``"0-4"`` -> [0, 1, 2, 3, 4]; ``"1,3,5-6"`` -> [1, 3, 5, 6]; None stays None."""
    if text is None or isinstance(text, list | tuple):
        return None if text is None else [int(v) for v in text]
    out: list[int] = []
    for part in str(text).split(","):
        part = part.strip()
        if not part:
            continue
        if "-" in part[1:]:
            lo, hi = part.split("-", 1) if not part.startswith("-") else (part, part)
            out.extend(range(int(lo), int(hi) + 1))
        else:
            out.append(int(part))
    return out


def _parse_list(text, cast=str):
    if text is None or isinstance(text, list | tuple):
        return None if text is None else [cast(v) for v in text]
    return [cast(v.strip()) for v in str(text).split(",") if v.strip()]


def _machine() -> dict:
    info = {
        "host": platform.node(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "cpu_count": os.cpu_count(),
        "processor": platform.processor() or platform.machine(),
    }
    try:
        import torch

        info["torch"] = torch.__version__
        info["cuda"] = torch.cuda.get_device_name(0) if torch.cuda.is_available() else None
    except Exception:  # pragma: no cover - torch always installed here
        pass
    return info


# -- runner --------------------------------------------------------------------------
def _plan(models, pretrain, seeds, lambdas, predictors, folds):
    """Runs in order: per seed, per model, the plain run then its Stage 1 variants."""
    modes = {"both": ("no", "yes"), "yes": ("yes",), "no": ("no",)}[pretrain]
    for seed in seeds:
        for model in models:
            for fold in folds:
                if model in ANCHORS:
                    yield model, "n/a", seed, NA, NA, fold
                    continue
                for mode in modes:
                    if mode == "no":
                        yield model, "no", seed, NA, NA, fold
                    else:
                        for lam in lambdas:
                            for pred in predictors:
                                yield model, "yes", seed, _fmt_lambda(lam), pred, fold


def run_benchmark(
    dataset="bciciv2b",
    protocol: str = "pooled",
    *,
    models=DEFAULT_MODELS,
    pretrain: str = "both",
    seeds=None,
    budget: str = "quick",
    out="skeegvid-benchmark",
    device: str = "cpu",
    subjects=None,
    lambda_cls=None,
    predictor=None,
    max_epochs: int | None = None,
    patience: int | None = None,
    data_path=None,
    sfreq: float | None = None,
    estimator_params: dict | None = None,
    verbose: bool = True,
    raise_errors: bool = False,
) -> pd.DataFrame:
    """Run (or resume) a benchmark grid and append its rows to ``<out>/results.csv``.

    Parameters
    ----------
    dataset : {"bciciv2b", "sim"} or dataset object
        ``"bciciv2b"``: the local BCI IV-2b export
        (:class:`~skeegvid.datasets.BCIIV2bLocal`, ``data_path`` or
        ``SKEEGVID_DATA``); ``"sim"``: 3 simulated VIG-48 subjects x 3 days.
        Any dataset :func:`~skeegvid.protocols.load_dataset` accepts works
        too (then pass ``sfreq`` unless it is a Bunch with ``sfreq``).
    protocol : {"pooled", "within", "loso"}
    models : list of str
        Network names (:data:`NETWORKS`) and anchors (:data:`ANCHORS`).
    pretrain : {"both", "yes", "no"}
        Which Stage 1 settings to run for the networks.
    seeds : list of int or str, optional
        E.g. ``"0-4"``; default the budget's seeds.
    budget : {"quick", "paper"}
    out : path-like
        Output folder (created).
    device : str
    subjects : list of int or str, optional
        Pooled/within: the subjects used. LOSO: the subjects held out in
        turn (the training pool is always every other subject).
    lambda_cls : list of float, optional
        Stage 1 guidance weights (default ``[0.1]``); several = ablation.
    predictor : list of str, optional
        Stage 1 predictors (default ``["rope"]``); several = ablation.
    max_epochs, patience : int, optional
        Override the budget's caps (recorded in the results).
    estimator_params : dict, optional
        Extra :class:`~skeegvid.EEGVIDClassifier` parameters.
    verbose : bool
        One line per run.
    raise_errors : bool
        Stop at the first failing run (default: log it to ``errors.log``,
        go on; it is retried on the next call).

    Returns
    -------
    DataFrame
        Every row of ``results.csv`` (old and new).
    """
    if protocol not in PROTOCOLS:
        raise ValueError(f"protocol must be one of {list(PROTOCOLS)}, got {protocol!r}.")
    if pretrain not in ("both", "yes", "no"):
        raise ValueError(f"pretrain must be 'both', 'yes' or 'no', got {pretrain!r}.")
    if budget not in BUDGETS:
        raise ValueError(f"budget must be one of {list(BUDGETS)}, got {budget!r}.")
    models = _parse_list(models) or list(DEFAULT_MODELS)
    unknown = [m for m in models if m not in NETWORKS and m not in ANCHORS]
    if unknown:
        raise ValueError(f"Unknown models {unknown}; choose from {list(DEFAULT_MODELS)}.")
    seeds = _parse_ints(seeds) or list(BUDGETS[budget]["seeds"])
    subjects = _parse_ints(subjects)
    lambdas = _parse_list(lambda_cls, float) or [0.1]
    predictors = _parse_list(predictor) or ["rope"]
    caps = {
        "max_epochs": int(max_epochs or BUDGETS[budget]["max_epochs"]),
        "patience": int(patience or BUDGETS[budget]["patience"]),
    }

    data, name, sfreq, grid = _resolve_dataset(dataset, data_path, sfreq)
    X, y, meta, _ = load_dataset(data, None if protocol == "loso" else subjects)
    loaded = (X, y, meta, name)  # load once, reuse for every run
    all_subjects = sorted(pd.unique(meta["subject"]).tolist())
    if protocol == "pooled":
        folds = ["all"]
    elif subjects is not None and protocol == "loso":
        folds = list(subjects)
    else:
        folds = all_subjects

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    csv = out / "results.csv"
    with open(out / "invocations.jsonl", "a") as fh:
        fh.write(
            json.dumps(
                {
                    "time": datetime.now(timezone.utc).isoformat(timespec="seconds"),
                    "argv": sys.argv,
                    "dataset": name,
                    "protocol": protocol,
                    "models": models,
                    "pretrain": pretrain,
                    "seeds": seeds,
                    "budget": budget,
                    **caps,
                    "device": device,
                    "subjects": subjects,
                    "lambda_cls": lambdas,
                    "predictor": predictors,
                    "machine": _machine(),
                }
            )
            + "\n"
        )

    done = _done_keys(_read_results(csv))
    plan = list(_plan(models, pretrain, seeds, lambdas, predictors, folds))
    todo = [
        run
        for run in plan
        if (name, protocol, run[0], run[1], str(run[2]), run[3], run[4], str(run[5]), budget)
        not in done
    ]
    log = (lambda msg: print(msg, file=sys.stderr, flush=True)) if verbose else (lambda msg: None)
    log(
        f"skeegvid benchmark: {len(plan)} runs, {len(plan) - len(todo)} already in {csv}, "
        f"{len(todo)} to go ({name}, {protocol}, budget {budget}: max_epochs "
        f"{caps['max_epochs']}, patience {caps['patience']})."
    )

    func = PROTOCOLS[protocol]
    for i, (model, mode, seed, lam, pred, fold) in enumerate(todo, 1):
        label = (
            f"[{i}/{len(todo)}] {protocol} {model} pretrain={mode}"
            + (f" lambda_cls={lam} predictor={pred}" if mode == "yes" else "")
            + f" seed={seed}"
            + ("" if fold == "all" else f" subject={fold}")
        )
        log(label + " ...")

        def factory(s, model=model, mode=mode, lam=lam, pred=pred):
            return make_estimator(
                model,
                pretrain=mode == "yes",
                seed=s,
                sfreq=sfreq,
                budget=budget,
                device=device,
                lambda_cls=0.1 if lam == NA else float(lam),
                predictor="rope" if pred == NA else pred,
                grid_shape=grid,
                **caps,
                **(estimator_params or {}),
            )

        kwargs = {"seeds": [seed], "model_name": model, "pretrain_label": mode, "verbose": False}
        if protocol == "loso":
            kwargs["subjects"], kwargs["held_out"] = None, [fold]
        elif protocol == "within":
            kwargs["subjects"] = [fold]
        start = time.perf_counter()
        try:
            rows = func(loaded, factory, **kwargs)
        except Exception as err:
            if raise_errors:
                raise
            with open(out / "errors.log", "a") as fh:
                fh.write(f"{label}\n{traceback.format_exc()}\n")
            log(f"    FAILED ({type(err).__name__}: {err}); logged to {out / 'errors.log'}")
            continue
        rows = rows.assign(
            lambda_cls=lam, predictor=pred, fold=str(fold), budget=budget, device=device, **caps
        )
        _append(csv, rows)
        first = rows.iloc[0]
        win = first["window_accuracy"]
        log(
            f"    window acc {'-' if pd.isna(win) else f'{win:.4f}'}, trial acc "
            f"{first['trial_accuracy']:.4f}, fit {first['fit_time']:.1f} s, "
            f"total {time.perf_counter() - start:.1f} s"
        )
    return _read_results(csv)


# -- report -----------------------------------------------------------------------------
#: The study's pooled cross-session window accuracy (SPEC §11): (family, model, pretrain).
STUDY_POOLED = {
    ("2a", "eegnet", "no"): (45.45, 1.08),
    ("2a", "deep4", "no"): (50.02, 0.18),
    ("2a", "conformer", "no"): (49.15, 0.51),
    ("2a", "eegvid", "no"): (40.00, 1.10),
    ("2a", "eegvid", "yes"): (51.30, 0.42),
    ("2b", "eegnet", "no"): (70.01, 0.19),
    ("2b", "deep4", "no"): (70.48, 0.40),
    ("2b", "conformer", "no"): (69.07, 1.00),
    ("2b", "eegvid", "no"): (67.67, 0.91),
    ("2b", "eegvid", "yes"): (75.90, 1.23),
}
#: The study's pooled Stage 1 gains (window-level points, SPEC §11).
STUDY_POOLED_GAIN = {
    ("2a", "eegnet"): 11.20,
    ("2b", "eegnet"): 6.41,
    ("2a", "deep4"): 19.29,
    ("2b", "deep4"): 7.09,
    ("2a", "conformer"): 6.38,
    ("2b", "conformer"): 6.92,
    ("2a", "eegvid"): 11.30,
    ("2b", "eegvid"): 8.23,
}
#: Subject-wise TLP accuracy and gain vs the plain backbone: (family, protocol, model).
STUDY_SUBJECTWISE = {
    ("2a", "within", "eegnet"): (53.38, 0.40),
    ("2b", "within", "eegnet"): (75.57, 3.88),
    ("2a", "loso", "eegnet"): (45.24, 8.30),
    ("2b", "loso", "eegnet"): (70.54, 3.02),
    ("2a", "within", "deep4"): (56.71, 5.59),
    ("2b", "within", "deep4"): (76.52, 6.36),
    ("2a", "loso", "deep4"): (54.19, 16.22),
    ("2b", "loso", "deep4"): (73.08, 5.69),
    ("2a", "within", "conformer"): (55.11, 6.59),
    ("2b", "within", "conformer"): (74.58, 5.27),
    ("2a", "loso", "conformer"): (42.04, 8.29),
    ("2b", "loso", "conformer"): (70.45, 3.26),
    ("2a", "within", "eegvid"): (48.76, 6.08),
    ("2b", "within", "eegvid"): (73.18, 6.31),
    ("2a", "loso", "eegvid"): (40.80, 7.25),
    ("2b", "loso", "eegvid"): (70.69, 5.50),
}
_FAMILY = {
    "bciciv2b": "2b",
    "BNCI2014-004": "2b",
    "BNCI2014_004": "2b",
    "BNCI2014-001": "2a",
    "BNCI2014_001": "2a",
}
_PROTOCOL_TITLE = {
    "pooled": "Pooled cross-session",
    "within": "Within-subject (training -> evaluation sessions)",
    "loso": "Leave-one-subject-out",
}


def study_reference(dataset: str, protocol: str, model: str, pretrain: str) -> str:
    """The study's window-level number for a table cell, as text ('' if none)."""
    fam = _FAMILY.get(dataset)
    if fam is None:
        return ""
    if protocol == "pooled":
        if (fam, model, pretrain) in STUDY_POOLED:
            mean, sd = STUDY_POOLED[fam, model, pretrain]
            return f"{mean:.2f} ± {sd:.2f}"
        if pretrain == "yes" and (fam, model, "no") in STUDY_POOLED:
            base = STUDY_POOLED[fam, model, "no"][0]
            gain = STUDY_POOLED_GAIN[fam, model]
            return f"{base + gain:.2f} (= {base:.2f} + {gain:.2f})"
        return ""
    if (fam, protocol, model) in STUDY_SUBJECTWISE:
        tlp, gain = STUDY_SUBJECTWISE[fam, protocol, model]
        return f"{tlp:.2f}" if pretrain == "yes" else f"{tlp - gain:.2f} (= {tlp:.2f} - {gain:.2f})"
    return ""


def study_gain(dataset: str, protocol: str, model: str) -> float | None:
    """The study's Stage 1 gain (points) for a backbone and protocol, or None."""
    fam = _FAMILY.get(dataset)
    if protocol == "pooled":
        return STUDY_POOLED_GAIN.get((fam, model))
    ref = STUDY_SUBJECTWISE.get((fam, protocol, model))
    return None if ref is None else ref[1]


def _pct(values) -> str:
    values = np.asarray(values, dtype=float) * 100
    values = values[np.isfinite(values)]
    if len(values) == 0:
        return "–"
    if len(values) == 1:
        return f"{values[0]:.2f}"
    return f"{values.mean():.2f} ± {values.std(ddof=1):.2f}"


def _pts(values) -> str:
    values = np.asarray(values, dtype=float) * 100
    values = values[np.isfinite(values)]
    if len(values) == 0:
        return "–"
    sd = f" ± {values.std(ddof=1):.2f}" if len(values) > 1 else ""
    return f"{values.mean():+.2f}{sd}"


def _k_of_n(deltas) -> str:
    deltas = np.asarray(deltas, dtype=float)
    deltas = deltas[np.isfinite(deltas)]
    return f"{int((deltas > 0).sum())} of {len(deltas)}" if len(deltas) else "–"


def _per_seed(frame: pd.DataFrame) -> pd.DataFrame:
    """One accuracy per run and seed: the 'all' row (pooled) or the mean over subjects."""
    group = [
        c
        for c in [
            "dataset",
            "protocol",
            "budget",
            "model",
            "pretrain",
            "lambda_cls",
            "predictor",
            "seed",
        ]
        if c in frame
    ]
    pooled = frame[frame["subject"] == "all"]
    subjectwise = frame[(frame["subject"] != "all") & (frame["protocol"] != "pooled")]
    parts = []
    if len(pooled):
        parts.append(
            pooled.assign(n_subjects=np.nan)[
                [*group, "window_accuracy", "trial_accuracy", "n_subjects"]
            ]
        )
    if len(subjectwise):
        agg = (
            subjectwise.groupby(group, dropna=False)
            .agg(
                window_accuracy=("window_accuracy", "mean"),
                trial_accuracy=("trial_accuracy", "mean"),
                n_subjects=("subject", "nunique"),
            )
            .reset_index()
        )
        parts.append(agg)
    return pd.concat(parts, ignore_index=True) if parts else pd.DataFrame(columns=group)


def _paired(frame: pd.DataFrame, level: str) -> pd.DataFrame:
    """Stage 1 change per backbone and config: rows (yes - no) paired on seed and subject."""
    on = ["dataset", "protocol", "budget", "model", "seed", "subject"]
    on = [c for c in on if c in frame]
    nets = frame[frame["pretrain"].isin(["yes", "no"])]
    yes = nets[nets["pretrain"] == "yes"]
    no = nets[nets["pretrain"] == "no"][[*on, "window_accuracy", "trial_accuracy"]]
    merged = yes.merge(no, on=on, suffixes=("", "_plain"))
    for lvl in ("window", "trial"):
        merged[f"delta_{lvl}"] = merged[f"{lvl}_accuracy"] - merged[f"{lvl}_accuracy_plain"]
    if level == "seed":
        per_seed_all = merged[merged["subject"] == "all"]
        sub = merged[(merged["subject"] != "all") & (merged["protocol"] != "pooled")]
        if len(sub):
            keys = [c for c in [*on, "lambda_cls", "predictor"] if c != "subject"]
            sub = sub.groupby(keys, dropna=False)[["delta_window", "delta_trial"]].mean()
            sub = sub.reset_index().assign(subject="mean")
        return pd.concat([per_seed_all, sub], ignore_index=True)
    return merged[merged["subject"] != "all"]


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return lines


def _config(row) -> str:
    if row["pretrain"] != "yes":
        return ""
    return f"λ={row['lambda_cls']}, {row['predictor']}"


def make_report(results_csv, out_dir=None) -> Path:
    """Write ``report.md`` and ``gains.png`` from a benchmark results file.

    Parameters
    ----------
    results_csv : path-like
        A ``results.csv`` written by :func:`run_benchmark` (or by hand with
        the same columns; ``lambda_cls``/``predictor``/``budget`` are
        optional).
    out_dir : path-like, optional
        Where to write (default: the CSV's folder).

    Returns
    -------
    Path
        The report's path.
    """
    results_csv = Path(results_csv)
    out_dir = Path(out_dir) if out_dir is not None else results_csv.parent
    out_dir.mkdir(parents=True, exist_ok=True)
    frame = _read_results(results_csv)
    for col, default in [("lambda_cls", NA), ("predictor", NA), ("budget", "")]:
        if col not in frame:
            frame[col] = default
        frame[col] = frame[col].fillna(default).astype(str)
    frame.loc[frame["pretrain"] != "yes", ["lambda_cls", "predictor"]] = NA
    frame["subject"] = frame["subject"].astype(str)
    frame["seed"] = frame["seed"].astype(int)

    lines = [
        "# skeegvid benchmark report",
        "",
        f"Source: `{results_csv}` ({len(frame)} rows). Accuracies in %, mean ± sd over "
        "seeds (sample sd). *Window* = every 1-s window decided alone (the study's level, "
        "SPEC §9); *trial* = the trial's windows' mean log-probability (skeegvid's addition; "
        "`tsrl`/`csp` decide on the whole trial and have no window level, `tsrl-win`/"
        "`csp-win` are fitted on 1-s windows). "
        "The study's numbers (SPEC §11) are window-level, from its own runs (patience 100, up "
        "to 10,000 epochs on a GPU); budgets differ, so compare with care. Study values "
        "written `a (= b + g)` are derived from the study's plain-backbone number and its "
        "reported Stage 1 gain.",
        "",
    ]
    if frame.empty:
        lines.append("No results yet.")
    per_seed = _per_seed(frame) if not frame.empty else pd.DataFrame()
    seed_pairs = _paired(frame, "seed") if not frame.empty else pd.DataFrame()
    subj_pairs = _paired(frame, "subject") if not frame.empty else pd.DataFrame()

    for (dataset, protocol, budget), block in (
        per_seed.groupby(["dataset", "protocol", "budget"], sort=False) if len(per_seed) else []
    ):
        lines += [
            f"## {_PROTOCOL_TITLE.get(protocol, protocol)} — {dataset}"
            + (f" (budget {budget})" if budget else ""),
            "",
        ]
        rows = []
        for keys, g in block.groupby(["model", "pretrain", "lambda_cls", "predictor"], sort=False):
            model, pretrain = keys[0], keys[1]
            info = {"pretrain": pretrain, "lambda_cls": keys[2], "predictor": keys[3]}
            n_sub = g["n_subjects"].max() if "n_subjects" in g else np.nan
            rows.append(
                [
                    model,
                    {"yes": "yes", "no": "no"}.get(pretrain, "–"),
                    _config(info),
                    f"{len(g)}" + ("" if pd.isna(n_sub) else f" × {int(n_sub)} subj."),
                    _pct(g["window_accuracy"]),
                    _pct(g["trial_accuracy"]),
                    study_reference(dataset, protocol, model, pretrain) or "–",
                ]
            )
        lines += _table(
            ["model", "Stage 1", "config", "seeds", "window acc", "trial acc", "study (window)"],
            rows,
        )
        lines.append("")

        # Paired Stage 1 change.
        sp = (
            seed_pairs[
                (seed_pairs["dataset"] == dataset)
                & (seed_pairs["protocol"] == protocol)
                & (seed_pairs["budget"] == budget)
            ]
            if len(seed_pairs)
            else seed_pairs
        )
        su = (
            subj_pairs[
                (subj_pairs["dataset"] == dataset)
                & (subj_pairs["protocol"] == protocol)
                & (subj_pairs["budget"] == budget)
            ]
            if len(subj_pairs)
            else subj_pairs
        )
        if len(sp):
            lines += ["### Stage 1 change (yes − no, same backbone, seed and subject; points)", ""]
            rows = []
            for (model, lam, pred), g in sp.groupby(
                ["model", "lambda_cls", "predictor"], sort=False
            ):
                s = su[
                    (su["model"] == model) & (su["lambda_cls"] == lam) & (su["predictor"] == pred)
                ]
                by_subject = s.groupby("subject")[["delta_window", "delta_trial"]].mean()
                gain = study_gain(dataset, protocol, model)
                per_seed_txt = ", ".join(
                    f"{v * 100:+.2f}"
                    for v in g.sort_values("seed")["delta_window"]
                    if np.isfinite(v)
                )
                rows.append(
                    [
                        model,
                        f"λ={lam}, {pred}",
                        _pts(g["delta_window"]),
                        _k_of_n(g["delta_window"]),
                        _pts(g["delta_trial"]),
                        _k_of_n(g["delta_trial"]),
                        _k_of_n(s["delta_window"]),
                        _k_of_n(by_subject["delta_window"]),
                        _k_of_n(by_subject["delta_trial"]),
                        per_seed_txt or "–",
                        "–" if gain is None else f"{gain:+.2f}",
                    ]
                )
            lines += _table(
                [
                    "backbone",
                    "config",
                    "Δ window",
                    "seeds + (window)",
                    "Δ trial",
                    "seeds + (trial)",
                    "seed×subject + (window)",
                    "subjects + (window)",
                    "subjects + (trial)",
                    "Δ window per seed",
                    "study Δ",
                ],
                rows,
            )
            lines += [
                "",
                "`k of n` counts positive paired changes: over seeds; over every "
                "(seed, subject) pair; over subjects (change averaged over seeds).",
                "",
            ]

        # Ablations: several lambda_cls or predictors for one backbone.
        tlp = block[block["pretrain"] == "yes"]
        for param, other in [("lambda_cls", "predictor"), ("predictor", "lambda_cls")]:
            abl = tlp.groupby(["model", other]).filter(lambda g, p=param: g[p].nunique() > 1)
            if abl.empty:
                continue
            lines += [f"### Ablation: {param}", ""]
            rows = [
                [m, o, v, str(len(g)), _pct(g["window_accuracy"]), _pct(g["trial_accuracy"])]
                for (m, o, v), g in abl.groupby(["model", other, param], sort=False)
            ]
            lines += _table(["model", other, param, "seeds", "window acc", "trial acc"], rows)
            lines.append("")

    fig_path = out_dir / "gains.png"
    _plot_gains(seed_pairs, fig_path)
    lines += [
        "## Figure",
        "",
        f"![Stage 1 gains per backbone]({fig_path.name})",
        "",
        "Per-seed paired Stage 1 change (points) per backbone, window (blue) and trial "
        "(orange) level; bars are means, black diamonds the study's gain.",
        "",
    ]
    report = out_dir / "report.md"
    report.write_text("\n".join(lines))
    return report


def _plot_gains(pairs: pd.DataFrame, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = (
        list(pairs.groupby(["dataset", "protocol", "budget"], sort=False)) if len(pairs) else []
    )
    fig, axes = plt.subplots(
        1, max(1, len(groups)), figsize=(4.5 * max(1, len(groups)), 3.6), squeeze=False
    )
    if not groups:
        axes[0, 0].text(0.5, 0.5, "no paired runs yet", ha="center", va="center")
        axes[0, 0].set_axis_off()
    for ax, ((dataset, protocol, _), g) in zip(axes[0], groups, strict=False):
        g = (
            g[(g["lambda_cls"] == "0.1") & (g["predictor"] == "rope")]
            if ((g["lambda_cls"] == "0.1") & (g["predictor"] == "rope")).any()
            else g
        )
        models = list(dict.fromkeys(g["model"]))
        for i, model in enumerate(models):
            m = g[g["model"] == model]
            for offset, lvl, color in [
                (-0.15, "window", "tab:blue"),
                (0.15, "trial", "tab:orange"),
            ]:
                vals = m[f"delta_{lvl}"].to_numpy(dtype=float) * 100
                vals = vals[np.isfinite(vals)]
                if len(vals):
                    ax.bar(i + offset, vals.mean(), width=0.28, color=color, alpha=0.35)
                    ax.scatter(np.full(len(vals), i + offset), vals, color=color, s=14, zorder=3)
            gain = study_gain(dataset, protocol, model)
            if gain is not None:
                ax.scatter([i], [gain], marker="D", color="black", s=24, zorder=4)
        ax.axhline(0, color="grey", lw=0.8)
        ax.set_xticks(range(len(models)), models, rotation=30)
        ax.set_ylabel("Stage 1 change (points)")
        ax.set_title(f"{dataset} {protocol}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# -- command line -------------------------------------------------------------------------
def add_benchmark_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``benchmark`` sub-command to an ``argparse`` subparsers object.

    Returns the sub-parser; its default ``func`` is :func:`run_benchmark_cli`.
    """
    p = subparsers.add_parser(
        "benchmark",
        help="Run the study's protocols (models x Stage 1 x seeds) and write a report.",
        description=(
            "Run (or resume) a benchmark grid and write results.csv/json, report.md and "
            "gains.png. Budgets: quick = max_epochs 30, patience 10, seeds 0-2 (fits a "
            "2-core CPU); paper = patience 100, max_epochs 10,000, seeds 0-4 (SPEC §10)."
        ),
    )
    p.add_argument("--dataset", default="bciciv2b", choices=["bciciv2b", "sim"])
    p.add_argument("--data", default=None, help="data folder (default: SKEEGVID_DATA)")
    p.add_argument(
        "--protocol", default="pooled", help="pooled, within, loso, or a comma-separated list"
    )
    p.add_argument(
        "--models",
        default=",".join(DEFAULT_MODELS),
        help=f"comma-separated, from {', '.join(DEFAULT_MODELS)}",
    )
    p.add_argument("--pretrain", default="both", choices=["both", "yes", "no"])
    p.add_argument("--seeds", default=None, help="e.g. 0-4 or 0,2 (default: the budget's)")
    p.add_argument("--budget", default="quick", choices=list(BUDGETS))
    p.add_argument("--max-epochs", type=int, default=None, help="override the budget's cap")
    p.add_argument("--patience", type=int, default=None, help="override the budget's patience")
    p.add_argument("--out", default="skeegvid-benchmark", help="output folder")
    p.add_argument("--device", default="cpu", help="cpu or cuda")
    p.add_argument(
        "--subjects", default=None, help="e.g. 1-9; for loso: the subjects held out in turn"
    )
    p.add_argument("--lambda-cls", default=None, help="Stage 1 weights, e.g. 0,0.1,0.2,0.3")
    p.add_argument("--predictor", default=None, help="e.g. rope,lstm,gru,transformer")
    p.add_argument(
        "--threads",
        type=int,
        default=None,
        help="torch threads (default: torch's); on a shared CPU use the free cores",
    )
    p.add_argument("--report-only", action="store_true", help="only rewrite the report")
    p.add_argument("--raise-errors", action="store_true", help="stop at the first failure")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(func=run_benchmark_cli)
    return p


def run_benchmark_cli(args: argparse.Namespace) -> int:
    """Run the ``benchmark`` sub-command from parsed arguments; returns the exit code."""
    out = Path(args.out)
    if getattr(args, "threads", None):
        import torch

        torch.set_num_threads(int(args.threads))
    if not args.report_only:
        for protocol in _parse_list(args.protocol):
            run_benchmark(
                args.dataset,
                protocol,
                models=args.models,
                pretrain=args.pretrain,
                seeds=args.seeds,
                budget=args.budget,
                out=out,
                device=args.device,
                subjects=args.subjects,
                lambda_cls=args.lambda_cls,
                predictor=args.predictor,
                max_epochs=args.max_epochs,
                patience=args.patience,
                data_path=args.data,
                verbose=not args.quiet,
                raise_errors=args.raise_errors,
            )
    csv = out / "results.csv"
    if not csv.is_file():
        print(f"No results in {out}.", file=sys.stderr)
        return 1
    report = make_report(csv, out)
    print(f"Report: {report}")
    return 0


def main(argv=None) -> int:
    """Run ``python -m skeegvid.benchmark ...`` (same flags as ``skeegvid benchmark``)."""
    parser = argparse.ArgumentParser(prog="skeegvid-benchmark")
    sub = parser.add_subparsers(dest="command", required=True)
    add_benchmark_parser(sub)
    args = parser.parse_args(["benchmark", *(sys.argv[1:] if argv is None else argv)])
    return args.func(args)


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
