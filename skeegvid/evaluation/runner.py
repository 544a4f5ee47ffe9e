"""The benchmark runner behind ``skeegvid benchmark``: the model grid and its runs (method §9–§10).

:func:`run_benchmark` runs the grid models x Stage 1 {yes, no} x seeds (x
``lambda_cls`` x predictor for the ablations) under one protocol, plus the
classical anchors, and appends each run's rows to ``<out>/results.csv`` as
soon as it ends (``results.json`` mirrors it). A run whose key is already in
the file is skipped, so an interrupted benchmark resumes where it stopped.

Run key: ``(dataset, protocol, model, pretrain, seed, lambda_cls, predictor,
objective, stage1_data, label_fraction, fold, budget)``; ``fold`` is ``"all"``
for the pooled protocol and the subject (the held-out one for LOSO)
otherwise, so within-subject and LOSO resume per subject. Each run is one
fit (:class:`~skeegvid.evaluation.grid.Run`).

Execution (:mod:`~skeegvid.evaluation.execution`): one fit at a time in this
process, ``n_jobs`` worker processes, or a ``dask.distributed`` cluster
(``scheduler``). Only this process (the driver) writes ``results.csv`` and
``invocations.jsonl``, and it holds the output folder's lock while it runs.
A fit that raises, or whose worker dies, is reported (``errors.log``) and
the grid goes on; the next call runs it again. Each network fit checkpoints
every epoch of both stages under ``<out>/checkpoints/`` and a new call
resumes an interrupted fit from its last epoch, with the result of an
uninterrupted fit; the checkpoint is deleted once the run's rows are written.

Unlabelled EEG (:mod:`~skeegvid.evaluation.semisupervised`): ``stage1_data``
``"train+test"`` adds Stage 1 runs whose fit also sees the test trials' EEG
without labels (the plain arms have no Stage 1, so they run once, on the
training trials); ``label_fraction`` below 1 hides the labels of the other
training trials, for every arm (a plain network then trains on the labelled
part only). Rows keep both in their own columns: the study's setting is
``stage1_data="train"``, ``label_fraction=1``.

Arms (``pretrain``, :class:`~skeegvid.evaluation.grid.Arm`): ``"no"`` is the
plain backbone (supervised only); ``"yes"`` runs Stage 1 then Stage 2;
``"matched"`` is the compute-matched plain baseline, the plain backbone
trained for as many epochs as the paired Stage 1 run's two stages together
(same seed and fold; it waits for that run's result, or takes it from the
results file), so that a Stage 1 gain cannot be just more training. Its
patience depends on the budget (:mod:`~skeegvid.evaluation.grid`).

Budgets: ``"quick"``, ``"cpu"`` and ``"paper"`` (the study's policy), in the
table of :mod:`~skeegvid.evaluation.grid`. Both stages use the budget's cap,
patience and learning rates (no learning-rate schedule); early stopping
watches 20 % of the TRAINING events (Stage 1: its selection score, Stage 2:
the validation loss) and restores the best epoch. ``results.csv`` records the
epochs and the restored epoch of each stage, ``hit_max_epochs`` and
``early_stopped``. The input standardisation is the estimators'
``scaling="channel"``, fitted on the training events only (not the
validation events split off inside ``fit``).

The results file's format is :mod:`~skeegvid.evaluation.results`;
:func:`~skeegvid.evaluation.report.make_report` turns it into ``report.md``
and ``gains.png``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd

from .data import _resolve_dataset, load_dataset
from .driver import Grid, execute
from .execution import PROTOCOLS, make_executor, threads_per_worker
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
from .results import (
    FULL,
    OBJECTIVES,
    _log_invocation,
    fmt_fraction,
    folder_lock,
    read_results,
)
from .schedule import parse_stop_by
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
    n_jobs: int = 1,
    scheduler: str | None = None,
    threads: int | None = None,
    checkpoint_dir=None,
) -> pd.DataFrame:
    """Run (or resume) a benchmark grid and append its rows to ``<out>/results.csv``.

    Parameters
    ----------
    dataset : {"bciciv2b", "sim"} or dataset object
        ``"bciciv2b"``: the local BCI IV-2b export (``data_path`` or
        ``SKEEGVID_DATA``); ``"sim"``: 3 simulated VIG-48 subjects x 3 days;
        or anything :func:`~skeegvid.evaluation.data.load_dataset` accepts
        (then pass ``sfreq`` unless it is a Bunch with ``sfreq``).
    protocol : {"pooled", "within", "loso"}
    models : list of str
        Network names (:data:`NETWORKS`) and anchors (:data:`ANCHORS`).
    pretrain : {"both", "yes", "no", "matched", "all"}
        The networks' arms: ``"both"`` = plain and Stage 1, ``"all"`` adds
        the compute-matched plain run (see the module docstring).
    seeds : list of int or str, optional
        E.g. ``"0-4"``; default the budget's seeds.
    budget : {"quick", "cpu", "paper"}
        See :mod:`~skeegvid.evaluation.grid`.
    out : path-like
        Output folder (created; locked while this call runs).
    device : str
        ``"cuda"`` places every fit on its worker's GPU.
    subjects : list of int or str, optional
        Pooled/within: the subjects used. LOSO: those held out in turn (the
        training pool is always every other subject).
    lambda_cls, predictor, objective : list, optional
        Stage 1 guidance weights (default ``[0.1]``), predictors (``["rope"]``)
        and objectives (``["full"]``; ``"ce"`` is CE-only); several = ablation.
    stage1_data : list of {"train", "train+test"}, optional
        What the Stage 1 runs fit on (default ``["train"]``).
    label_fraction : list of float, optional
        Fractions of labelled training trials (default ``[1]``).
    max_epochs, patience : int, optional
        Override the budget's caps (recorded in the results).
    data_path : path-like, optional
        The data folder for ``"bciciv2b"``.
    sfreq : float, optional
        Sampling rate of an array dataset.
    estimator_params : dict, optional
        Extra :class:`~skeegvid.EEGVIDClassifier` / :class:`~skeegvid.TLPPretrainer`
        parameters.
    verbose : bool
        A progress bar (fits done of planned, time left) and one line per run, on stderr.
    epoch_log : bool
        Also print every fit's epoch log (skorch's table per stage; serial runs).
    stop_by : str or datetime, optional
        Start no run expected to end after this time (``"19:05"`` or an ISO
        date-time); see :mod:`~skeegvid.evaluation.schedule`.
    raise_errors : bool
        Stop at the first failing run (default: log it to ``errors.log``, go
        on; it is retried on the next call).
    n_jobs : int, default=1
        Worker processes on this machine (1: fits run in this process).
    scheduler : str, optional
        Address of a ``dask.distributed`` scheduler to run the fits on.
    threads : int, optional
        Torch threads of each fit (default: with ``n_jobs > 1``, the free cores
        shared among the workers, at least one each; otherwise the process's
        setting).
    checkpoint_dir : path-like, optional
        Where the fits checkpoint every epoch (default ``<out>/checkpoints``),
        e.g. a folder that outlives the machine when ``out`` does not (a
        cluster's persistent scratch). Each output folder gets a subfolder of
        its own there. With ``scheduler``, a file system the workers share.

    Returns
    -------
    DataFrame
        Every row of ``results.csv`` (old and new).
    """
    options = dict(locals())  # every argument above, checked and used by _run
    return _run(**options)


def _run(
    dataset, protocol, out, verbose, n_jobs, scheduler, checkpoint_dir, **options
) -> pd.DataFrame:
    """:func:`run_benchmark` once its arguments are bound."""
    check_choice("protocol", protocol, PROTOCOLS)
    grid = _grid(protocol, **options)
    grid.out = out = Path(out)
    grid.checkpoints = None if checkpoint_dir is None else Path(checkpoint_dir)
    grid.log = _logger(verbose)
    with folder_lock(out):  # before the data: a second call on the folder stops at once
        data, grid.name, grid.sfreq, grid.grid_shape = _resolve_dataset(
            dataset, options["data_path"], options["sfreq"]
        )
        subjects = _parse_ints(options["subjects"])
        X, y, meta, _ = load_dataset(data, None if protocol == "loso" else subjects)
        loaded = (X, y, meta, grid.name)  # loaded once in this process, reused by its fits
        if protocol == "pooled":
            folds = ["all"]
        elif subjects is not None and protocol == "loso":
            folds = list(subjects)
        else:
            folds = sorted(pd.unique(meta["subject"]).tolist())
        grid.subjects = None if protocol == "loso" or subjects is None else tuple(subjects)
        if grid.threads is None and not scheduler and int(n_jobs) > 1:
            # N workers that each take every core run up to 10x slower: share them
            grid.threads = threads_per_worker(int(n_jobs))
        _log_invocation(out / "invocations.jsonl", grid.record())
        plan = list(plan_runs(grid.models, grid.pretrain, grid.seeds, *grid.axes, folds))
        executor = make_executor(n_jobs, scheduler)
        try:
            # workers load a named dataset themselves; arrays travel with the tasks
            remote = executor.capacity > 1 or scheduler
            named = not isinstance(data, dict | tuple | list) and not hasattr(data, "keys")
            execute(grid, plan, executor, data if remote and named else loaded, verbose)
        finally:
            executor.close()
    return read_results(out / "results.csv")


def _grid(protocol: str, **options) -> Grid:
    """The grid's settings from :func:`run_benchmark`'s arguments (checked)."""
    deadline = None if options["stop_by"] is None else parse_stop_by(options["stop_by"])
    check_choice("pretrain", options["pretrain"], ARMS)
    budget = options["budget"]
    check_choice("budget", budget, BUDGETS)
    models = _parse_list(options["models"]) or list(DEFAULT_MODELS)
    unknown = [m for m in models if m not in NETWORKS and m not in ANCHORS]
    if unknown:
        raise ValueError(f"Unknown models {unknown}; choose from {list(DEFAULT_MODELS)}.")
    objectives = _parse_list(options["objective"]) or [FULL]
    stage1_data = _parse_list(options["stage1_data"]) or ["train"]
    for what, values, allowed in [
        ("objectives", objectives, OBJECTIVES),
        ("stage1_data", stage1_data, STAGE1_DATA),
    ]:
        bad = [v for v in values if v not in allowed]
        if bad:
            raise ValueError(f"Unknown {what} {bad}; choose from {list(allowed)}.")
    fractions = _parse_list(options["label_fraction"], float) or [1.0]
    epoch_log = {"verbose": 1} if options["epoch_log"] else {}
    if options["threads"] is not None and int(options["threads"]) < 1:
        raise ValueError(f"threads must be a positive integer, got {options['threads']}.")
    return Grid(
        protocol=protocol,
        budget=budget,
        models=models,
        seeds=_parse_ints(options["seeds"]) or list(BUDGETS[budget]["seeds"]),
        lambdas=_parse_list(options["lambda_cls"], float) or [0.1],
        predictors=_parse_list(options["predictor"]) or ["rope"],
        objectives=objectives,
        stage1_data=stage1_data,
        fractions=[fmt_fraction(check_label_fraction(f)) for f in fractions],
        max_epochs=int(options["max_epochs"] or BUDGETS[budget]["max_epochs"]),
        patience=int(options["patience"] or BUDGETS[budget]["patience"]),
        device=options["device"],
        pretrain=options["pretrain"],
        fit_params={**epoch_log, **(options["estimator_params"] or {})},
        threads=options["threads"],
        deadline=deadline,
        raise_errors=options["raise_errors"],
    )


def _logger(verbose: bool):
    """Print a line on stderr above the progress bar (or nothing, when not verbose)."""
    if not verbose:
        return lambda msg: None
    from tqdm import tqdm

    return lambda msg: tqdm.write(msg, file=sys.stderr)
