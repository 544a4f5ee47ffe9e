"""The benchmark runner behind ``skeegvid benchmark``: the model grid and its runs (method §9–§10).

:func:`run_benchmark` runs the grid models x Stage 1 {yes, no} x seeds (x
``lambda_cls`` x predictor for the ablations) under one protocol, plus the
classical anchors, and appends each run's rows to ``<out>/results.csv`` as
soon as it ends (``results.json`` mirrors it). A run whose key is already in
the file is skipped, so an interrupted benchmark resumes where it stopped.

Run key: ``(dataset, protocol, model, pretrain, seed, lambda_cls, predictor,
objective, stage1_data, label_fraction, fold, budget)``; ``fold`` is ``"all"``
for the pooled protocol and the subject (the held-out one for LOSO)
otherwise, so within-subject and LOSO resume per subject.

Unlabelled EEG (:mod:`~skeegvid.evaluation.semisupervised`): ``stage1_data``
``"train+test"`` adds Stage 1 runs whose fit also sees the test trials' EEG
without labels (the plain arms have no Stage 1, so they run once, on the
training trials); ``label_fraction`` below 1 hides the labels of the other
training trials, for every arm (a plain network then trains on the labelled
part only). Rows keep both in their own columns: the study's setting is
``stage1_data="train"``, ``label_fraction=1``.

Arms (``pretrain``): ``"no"`` is the plain backbone (supervised only);
``"yes"`` runs Stage 1 then Stage 2; ``"matched"`` is the compute-matched
plain baseline, the plain backbone trained for as many epochs as the paired
Stage 1 run's two stages together (same seed and fold; it runs after it and
reads its epochs from the results file), with the best validation epoch
restored, so that a Stage 1 gain cannot be just more training.

Budgets (method §10 is ``"paper"``):

=========  ==========  ========  ===========  =============  =====================
budget     max_epochs  patience  lr S1 / S2   default seeds  meant for
=========  ==========  ========  ===========  =============  =====================
quick      30          10        3e-4 / 1e-4  0, 1, 2        a 2-core CPU, a first look
cpu        150         10        1e-3 / 1e-3  0 .. 4         a 2-core CPU, converged
paper      10,000      100       3e-4 / 1e-4  0 .. 4         the study's policy, on a GPU
=========  ==========  ========  ===========  =============  =====================

Both stages use the budget's cap, patience and learning rates; early stopping
watches 20 % of the TRAINING events (Stage 1: its selection score, Stage 2:
the validation loss) and restores the best epoch. Under ``cpu`` both stages
of EEGNet and ShallowFBCSPNet stop on a plateau well before the cap on 2b
(``results.csv`` records the epochs and the restored epoch of each stage,
and ``hit_max_epochs``). The input standardisation is the estimators'
``scaling="channel"``, fitted on the training events only (not the
validation events split off inside ``fit``).

The results file's format is :mod:`~skeegvid.evaluation.results`;
:func:`~skeegvid.evaluation.report.make_report` turns it into ``report.md``
and ``gains.png``.
"""

from __future__ import annotations

import sys
import time
import traceback
from pathlib import Path

import pandas as pd

from .data import _resolve_dataset, load_dataset
from .grid import (
    ANCHORS,
    ARMS,
    BUDGETS,
    DEFAULT_MODELS,
    NETWORKS,
    _parse_ints,
    _parse_list,
    check_choice,
    make_estimator,
    plan_runs,
)
from .protocols import leave_one_subject_out, pooled_cross_session, within_subject
from .results import (
    FULL,
    NA,
    OBJECTIVES,
    _append,
    _done_keys,
    _fmt_lambda,
    _log_invocation,
    _read_results,
    fmt_fraction,
    select_rows,
)
from .schedule import parse_stop_by, too_late
from .semisupervised import STAGE1_DATA, check_label_fraction

__all__ = [
    "ANCHORS",
    "ARMS",
    "BUDGETS",
    "DEFAULT_MODELS",
    "NETWORKS",
    "PROTOCOLS",
    "make_estimator",
    "run_benchmark",
]

#: Protocol name -> protocol function.
PROTOCOLS = {
    "pooled": pooled_cross_session,
    "within": within_subject,
    "loso": leave_one_subject_out,
}


# -- runner --------------------------------------------------------------------------
def _matched_epochs(csv: Path, key: dict) -> int | None:
    """Stage 1 + Stage 2 epochs of the paired Stage 1 run in ``csv`` (None if not there)."""
    frame = _read_results(csv)
    if frame.empty:
        return None
    rows = select_rows(frame, **key)
    if rows.empty or rows["stage1_epochs"].isna().all():
        return None
    first = rows.iloc[0]
    return int(first["stage1_epochs"]) + int(first["stage2_epochs"])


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
    objective=None,
    stage1_data=None,
    label_fraction=None,
    max_epochs: int | None = None,
    patience: int | None = None,
    data_path=None,
    sfreq: float | None = None,
    estimator_params: dict | None = None,
    verbose: bool = True,
    epoch_log: bool = False,
    stop_by=None,
    raise_errors: bool = False,
) -> pd.DataFrame:
    """Run (or resume) a benchmark grid and append its rows to ``<out>/results.csv``.

    Parameters
    ----------
    dataset : {"bciciv2b", "sim"} or dataset object
        ``"bciciv2b"``: the local BCI IV-2b export
        (:class:`~skeegvid.datasets.BCIIV2bLocal`, ``data_path`` or
        ``SKEEGVID_DATA``); ``"sim"``: 3 simulated VIG-48 subjects x 3 days.
        Any dataset :func:`~skeegvid.evaluation.data.load_dataset` accepts works
        too (then pass ``sfreq`` unless it is a Bunch with ``sfreq``).
    protocol : {"pooled", "within", "loso"}
    models : list of str
        Network names (:data:`NETWORKS`) and anchors (:data:`ANCHORS`).
    pretrain : {"both", "yes", "no", "matched", "all"}
        Which arms to run for the networks: ``"both"`` = plain and Stage 1,
        ``"all"`` adds the compute-matched plain run (see the module
        docstring).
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
    objective : list of str, optional
        Stage 1 objectives (default ``["full"]``; ``"ce"`` is CE-only).
    stage1_data : list of {"train", "train+test"}, optional
        What the Stage 1 runs fit on (default ``["train"]``); ``"train+test"``
        adds the test trials' EEG without labels (see the module docstring).
    label_fraction : list of float, optional
        Fractions of labelled training trials (default ``[1]``); each is its
        own configuration for every arm.
    max_epochs, patience : int, optional
        Override the budget's caps (recorded in the results).
    estimator_params : dict, optional
        Extra :class:`~skeegvid.EEGVIDClassifier` parameters.
    verbose : bool
        One line per run (on stderr).
    epoch_log : bool
        Also print every fit's epoch log (skorch's table for each stage, on
        stdout): a leave-one-subject-out fit can run for half an hour.
        Changes no result; ``verbose`` in ``estimator_params`` wins.
    stop_by : str or datetime, optional
        Start no run expected to end after this time: ``"19:05"`` (today)
        or an ISO date-time, for a session or a machine lent until then. A
        run's expected duration is the median fit time of the latest five
        runs of its arm in the results file; a run whose arm never ran starts
        while the time has not passed. Skipped runs stay to do: the next call
        resumes them (``skeegvid.evaluation.schedule``).
    raise_errors : bool
        Stop at the first failing run (default: log it to ``errors.log``,
        go on; it is retried on the next call).
    data_path : path-like, optional
        The data folder for ``"bciciv2b"`` (default: ``SKEEGVID_DATA`` or ``../shared/data``).
    sfreq : float, optional
        Sampling rate of an array dataset.

    Returns
    -------
    DataFrame
        Every row of ``results.csv`` (old and new).
    """
    check_choice("protocol", protocol, PROTOCOLS)
    deadline = None if stop_by is None else parse_stop_by(stop_by)
    check_choice("pretrain", pretrain, ARMS)
    check_choice("budget", budget, BUDGETS)
    models = _parse_list(models) or list(DEFAULT_MODELS)
    unknown = [m for m in models if m not in NETWORKS and m not in ANCHORS]
    if unknown:
        raise ValueError(f"Unknown models {unknown}; choose from {list(DEFAULT_MODELS)}.")
    seeds = _parse_ints(seeds) or list(BUDGETS[budget]["seeds"])
    subjects = _parse_ints(subjects)
    lambdas = _parse_list(lambda_cls, float) or [0.1]
    predictors = _parse_list(predictor) or ["rope"]
    objectives = _parse_list(objective) or [FULL]
    bad = [o for o in objectives if o not in OBJECTIVES]
    if bad:
        raise ValueError(f"Unknown objectives {bad}; choose from {list(OBJECTIVES)}.")
    stage1_data = _parse_list(stage1_data) or ["train"]
    bad = [d for d in stage1_data if d not in STAGE1_DATA]
    if bad:
        raise ValueError(f"Unknown stage1_data {bad}; choose from {list(STAGE1_DATA)}.")
    fractions = _parse_list(label_fraction, float) or [1.0]
    fractions = [fmt_fraction(check_label_fraction(f)) for f in fractions]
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
    _log_invocation(
        out / "invocations.jsonl",
        {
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
            "objective": objectives,
            "stage1_data": stage1_data,
            "label_fraction": fractions,
        },
    )

    done = _done_keys(_read_results(csv))
    plan = list(
        plan_runs(
            models, pretrain, seeds, lambdas, predictors, objectives, stage1_data, fractions, folds
        )
    )
    todo = [
        run
        for run in plan
        if (name, protocol, run[0], run[1], str(run[2]), *run[3:8], str(run[8]), budget) not in done
    ]
    log = (lambda msg: print(msg, file=sys.stderr, flush=True)) if verbose else (lambda msg: None)
    fit_params = {**({"verbose": 1} if epoch_log else {}), **(estimator_params or {})}
    log(
        f"skeegvid benchmark: {len(plan)} runs, {len(plan) - len(todo)} already in {csv}, "
        f"{len(todo)} to go ({name}, {protocol}, budget {budget}: max_epochs "
        f"{caps['max_epochs']}, patience {caps['patience']}"
        + (f"; stop-by {deadline:%Y-%m-%d %H:%M})." if deadline else ").")
    )

    func = PROTOCOLS[protocol]
    not_started = 0
    for i, (model, mode, seed, lam, pred, objective, data, frac, fold) in enumerate(todo, 1):
        label = (
            f"[{i}/{len(todo)}] {protocol} {model} pretrain={mode}"
            + (f" lambda_cls={lam} predictor={pred} objective={objective}" if mode == "yes" else "")
            + (f" stage1_data={data}" if data != "train" else "")
            + (f" label_fraction={frac}" if frac != "1" else "")
            + f" seed={seed}"
            + ("" if fold == "all" else f" subject={fold}")
        )
        run_caps = dict(caps)
        if mode == "matched":
            paired = {
                "dataset": name,
                "protocol": protocol,
                "model": model,
                "pretrain": "yes",
                "seed": seed,
                "lambda_cls": _fmt_lambda(lambdas[0]),
                "predictor": predictors[0],
                "objective": FULL if FULL in objectives else objectives[0],
                "stage1_data": "train",
                "label_fraction": frac,
                "fold": fold,
                "budget": budget,
            }
            epochs = _matched_epochs(csv, paired)
            if epochs is None:
                log(f"{label}: skipped, its paired Stage 1 run is not in {csv} yet.")
                continue
            # every epoch runs (patience = the cap); the best validation epoch is restored
            run_caps = {"max_epochs": epochs, "patience": epochs}
            label += f" ({epochs} epochs)"
        arm = {"model": model, "pretrain": mode, "stage1_data": data, "label_fraction": frac}
        why = (
            too_late(
                _read_results(csv), deadline, dataset=name, protocol=protocol, budget=budget, **arm
            )
            if deadline
            else None
        )
        if why:
            log(f"{label}: not started ({why}).")
            not_started += 1
            continue
        log(label + " ...")

        def factory(
            s, model=model, mode=mode, lam=lam, pred=pred, objective=objective, run_caps=run_caps
        ):
            return make_estimator(
                model,
                pretrain=mode == "yes",
                seed=s,
                sfreq=sfreq,
                budget=budget,
                device=device,
                lambda_cls=0.1 if lam == NA else float(lam),
                predictor="rope" if pred == NA else pred,
                objective=FULL if objective == NA else objective,
                grid_shape=grid,
                **run_caps,
                **fit_params,
            )

        kwargs = {
            "seeds": [seed],
            "model_name": model,
            "pretrain_label": mode,
            "verbose": False,
            "stage1_data": data,
            "label_fraction": float(frac),
        }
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
            label_fraction=frac,
            lambda_cls=lam,
            predictor=pred,
            objective=objective,
            fold=str(fold),
            budget=budget,
            device=device,
            **run_caps,
        )
        if not _append(csv, rows):
            log(f"    {csv} already holds this run (another invocation wrote it): not appended")
            continue
        first = rows.iloc[0]
        win = first["window_accuracy"]
        epochs_note = "".join(
            f", {stage} epochs {int(first[f'{stage}_epochs'])}"
            f" (best {int(first[f'{stage}_best_epoch'])})"
            for stage in ("stage1", "stage2")
            if not pd.isna(first[f"{stage}_epochs"])
        )
        log(
            f"    window acc {'-' if pd.isna(win) else f'{win:.4f}'}, trial acc "
            f"{first['trial_accuracy']:.4f}, fit {first['fit_time']:.1f} s{epochs_note}, "
            f"total {time.perf_counter() - start:.1f} s"
        )
    if not_started:
        log(f"{not_started} runs not started before the stop-by time: the next call resumes them.")
    return _read_results(csv)
