"""The benchmark's driver: it submits the grid's fits, waits for them, and writes every row.

:func:`execute` keeps up to ``executor.capacity`` fits running. A
compute-matched run starts once its paired Stage 1 run's epochs are known:
from this call's result (in memory) or from a row already in the results
file. Under budget ``paper`` a matched run that would repeat its plain run
(:func:`~skeegvid.evaluation.matched.equal_to_plain`) is written from the
plain run's rows, without a second fit. Each finished fit's rows are
appended at once (only here: workers write nothing but their checkpoints),
its checkpoint is then deleted, and the progress bar counts it. A failed fit
(an exception, or a worker that died) is logged to ``errors.log`` and the
rest goes on; the next call runs it again (from its checkpoint).
"""

from __future__ import annotations

import hashlib
import shutil
import signal
import sys
import threading
import time
import traceback
from contextlib import contextmanager
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path

import numpy as np
import pandas as pd

from .execution import FitTask, fit_run
from .grid import BUDGETS, Arm, Run
from .matched import equal_to_plain, matched_rows, plain_rows, repeats_how
from .results import (
    FULL,
    _append,
    _done_keys,
    _keys,
    fmt_lambda,
    read_results,
    versions_text,
)
from .schedule import time_left as _eta
from .schedule import too_late

__all__ = ["Grid", "Interrupted", "execute"]


class Interrupted(BaseException):
    """Ctrl-C while the grid runs: the fits stop at once and resume from their checkpoints.

    Not a ``KeyboardInterrupt``: skorch takes that for "end training now"
    and would finish the fit with fewer epochs, whose row would then count.
    """


@contextmanager
def _ctrl_c_aborts():
    """Make Ctrl-C raise :class:`Interrupted` (in the main thread) for the life of the block."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def abort(signum, frame):
        raise Interrupted("interrupted: the next call resumes the unfinished fits")

    previous = signal.signal(signal.SIGINT, abort)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


@dataclass
class Grid:
    """One :func:`~skeegvid.evaluation.runner.run_benchmark` call's settings (checked)."""

    protocol: str
    budget: str
    models: list
    seeds: list
    lambdas: list
    predictors: list
    objectives: list
    stage1_data: list
    fractions: list
    max_epochs: int
    patience: int
    device: str
    pretrain: str = "both"
    fit_params: dict = field(default_factory=dict)
    threads: int | None = None
    deadline: datetime | None = None
    raise_errors: bool = False
    name: str = ""
    sfreq: float = 0.0
    grid_shape: tuple | None = None
    subjects: tuple | None = None
    out: Path = Path(".")
    checkpoints: Path | None = None
    log: object = print

    @property
    def axes(self) -> tuple:
        """The Stage 1 axes and label fractions, in :func:`plan_runs`'s order."""
        return self.lambdas, self.predictors, self.objectives, self.stage1_data, self.fractions

    @property
    def csv(self) -> Path:
        """The results file."""
        return self.out / "results.csv"

    def record(self) -> dict:
        """The call's settings for ``invocations.jsonl``."""
        return {
            "dataset": self.name,
            "protocol": self.protocol,
            "models": self.models,
            "pretrain": self.pretrain,
            "seeds": self.seeds,
            "budget": self.budget,
            "max_epochs": self.max_epochs,
            "patience": self.patience,
            "device": self.device,
            "subjects": None if self.subjects is None else list(self.subjects),
            "lambda_cls": self.lambdas,
            "predictor": self.predictors,
            "objective": self.objectives,
            "stage1_data": self.stage1_data,
            "label_fraction": self.fractions,
            "fit_threads": self.threads,
        }

    def key(self, run: Run) -> tuple[str, ...]:
        """The run's key in the results file."""
        return run.key(self.name, self.protocol, self.budget)

    def paired(self, run: Run) -> Run:
        """The Stage 1 run a compute-matched run is paired with."""
        objective = FULL if FULL in self.objectives else self.objectives[0]
        return run.paired_tlp(fmt_lambda(self.lambdas[0]), self.predictors[0], objective)

    def plain_pair(self, run: Run) -> Run:
        """The plain run of a compute-matched run (same model, seed, fold and labels)."""
        return run._replace(arm=Arm.PLAIN)

    def caps(self, run: Run, tlp_epochs: int | None) -> dict:
        """``max_epochs`` and ``patience`` of a run (a matched run: from its pair's epochs)."""
        if run.arm is not Arm.MATCHED:
            return {"max_epochs": self.max_epochs, "patience": self.patience}
        # quick/cpu: every epoch runs (patience = the cap); paper: the budget's patience
        keep = BUDGETS[self.budget]["matched_patience"]
        return {"max_epochs": tlp_epochs, "patience": self.patience if keep else tlp_epochs}

    def checkpoint_dir(self, run: Run) -> Path:
        """The run's checkpoint folder: ``<out>/checkpoints/<fit>``, or ``<chosen>/<out>-<tag>/``.

        A chosen folder may serve several output folders, and a run's key leaves
        out ``--param``: the digest of the output folder's absolute path keeps
        two grids from resuming each other's fits.
        """
        digest = hashlib.sha1("|".join(self.key(run)).encode()).hexdigest()[:10]
        root = self.out / "checkpoints"
        if self.checkpoints is not None:
            where = self.out.resolve()
            tag = hashlib.sha1(str(where).encode()).hexdigest()[:8]
            root = Path(self.checkpoints) / f"{where.name}-{tag}"
        return root / f"{run.model}-{run.arm.value}-s{run.seed}-{digest}"


def _tlp_epochs(frame: pd.DataFrame) -> dict:
    """Stage 1 + Stage 2 epochs of every Stage 1 run in the file, by run key."""
    rows = frame[(frame["pretrain"] == Arm.TLP.value) & frame["stage1_epochs"].notna()]
    return {
        key: int(s1) + int(s2)
        for key, s1, s2 in zip(_keys(rows), rows["stage1_epochs"], rows["stage2_epochs"])
    }


def _rows(grid: Grid, run: Run, caps: dict, rows: pd.DataFrame, prov: dict) -> pd.DataFrame:
    """A fit's protocol rows with the runner's columns."""
    epochs = rows["stage2_epochs"]
    host = prov["machine"].get("host", "")
    cuda = prov["machine"].get("cuda")
    return rows.assign(
        label_fraction=run.label_fraction,
        lambda_cls=run.lambda_cls,
        predictor=run.predictor,
        objective=run.objective,
        fold=str(run.fold),
        budget=grid.budget,
        device=grid.device,
        **caps,
        # Stage 2 (the plain arms' only stage) ended on its patience before its cap
        early_stopped=[np.nan if pd.isna(e) else bool(e < caps["max_epochs"]) for e in epochs],
        threads=prov["threads"],
        versions=versions_text(prov["versions"]),
        host=f"{host} ({cuda})" if cuda and str(grid.device).startswith("cuda") else host,
    )


def _summary(rows: pd.DataFrame, seconds: float) -> str:
    first = rows.iloc[0]
    win = first["window_accuracy"]
    epochs = "".join(
        f", {stage} epochs {int(first[f'{stage}_epochs'])}"
        f" (best {int(first[f'{stage}_best_epoch'])})"
        for stage in ("stage1", "stage2")
        if not pd.isna(first[f"{stage}_epochs"])
    )
    return (
        f"    window acc {'-' if pd.isna(win) else f'{win:.4f}'}, trial acc "
        f"{first['trial_accuracy']:.4f}, fit {first['fit_time']:.1f} s{epochs}, "
        f"total {seconds:.1f} s"
    )


class _State:
    """What the driver knows while the grid runs."""

    def __init__(self, grid: Grid, todo: list[Run], frame: pd.DataFrame, capacity: int = 1):
        self.capacity = max(int(capacity), 1)  # fits that run at once
        self.parallel = self.capacity > 1
        self.durations: list[float] = []  # wall seconds of each fit finished this call
        self.queue = list(todo)
        self.inflight: dict = {}  # future -> (run, caps, label, start)
        self.epochs = _tlp_epochs(frame)  # Stage 1 run key -> its two stages' epochs
        self.plain = plain_rows(frame)  # plain run key -> its rows
        self.failed: set = set()
        self.not_started = 0
        self.numbered = 0  # runs given a number in the log so far
        self.done, self.total = 0, len(todo)  # fits written; fits this call will run
        self.grid = grid

    def pending(self, run: Run) -> bool:
        """Whether ``run`` is still queued or running in this call."""
        return run in self.queue or run in [v[0] for v in self.inflight.values()]

    def start(self, run: Run) -> _Start:
        """Whether ``run`` waits, is skipped, fits (with its caps) or copies plain rows."""
        if run.arm is not Arm.MATCHED:
            return _Start("fit", caps=self.grid.caps(run, None))
        pair = self.grid.paired(run)
        epochs = self.epochs.get(self.grid.key(pair))
        if epochs is None:
            return _Start("wait" if self.pending(pair) else "skip")
        fit = _Start("fit", caps=self.grid.caps(run, epochs))
        if not BUDGETS[self.grid.budget]["matched_patience"]:
            return fit
        plain = self.grid.plain_pair(run)
        rows = self.plain.get(self.grid.key(plain))
        if rows is None:
            # wait for the plain run if this call runs it: it may make this fit needless
            return _Start("wait") if self.pending(plain) else fit
        return _Start("copy", rows=rows) if equal_to_plain(self.grid, fit.caps, rows) else fit


@dataclass(frozen=True)
class _Start:
    """What :meth:`_State.start` decided for a run: ``action`` is ``"wait"``, ``"skip"``,
    ``"fit"`` (under ``caps``) or ``"copy"`` (the plain ``rows`` it would repeat)."""

    action: str
    caps: dict | None = None
    rows: pd.DataFrame | None = None


def execute(grid: Grid, plan: list[Run], executor, data, verbose: bool) -> None:
    """Run the plan's runs that are not in the results file yet, and append their rows.

    Parameters
    ----------
    grid : Grid
    plan : list of Run
    executor : SerialExecutor, ProcessExecutor or DaskExecutor
    data : tuple or dataset object
        What each task receives (see :func:`~skeegvid.evaluation.execution.fit_run`).
    verbose : bool
        Show the progress bar.
    """
    from tqdm import tqdm

    frame = read_results(grid.csv)
    done = _done_keys(frame)
    todo = [run for run in plan if grid.key(run) not in done]
    if executor.capacity > 1:
        # Longest first (Stage 1 runs, which the matched arms also wait for), so that the
        # last fits do not leave workers idle; serially the plan's order is kept.
        todo.sort(key=lambda run: run.arm is not Arm.TLP)
    grid.log(
        f"skeegvid benchmark: {len(plan)} runs, {len(plan) - len(todo)} already in {grid.csv}, "
        f"{len(todo)} to go ({grid.name}, {grid.protocol}, budget {grid.budget}: max_epochs "
        f"{grid.max_epochs}, patience {grid.patience}"
        + (f"; stop-by {grid.deadline:%Y-%m-%d %H:%M})." if grid.deadline else ").")
    )
    state = _State(grid, todo, frame, executor.capacity)
    handle = executor.put(data)
    # a bar on a terminal; in a log file, each fit's line says how many are done and left
    bar = tqdm(
        total=len(todo),
        disable=not (verbose and sys.stderr.isatty()),
        file=sys.stderr,
        unit="fit",
        smoothing=0,
        leave=False,
    )
    try:
        with _ctrl_c_aborts():
            while state.queue or state.inflight:
                _submit(state, executor, handle, bar, len(todo))
                if not state.inflight:
                    break
                for future in executor.wait(list(state.inflight)):
                    _collect(state, future, bar)
    finally:
        bar.close()
    if state.not_started:
        grid.log(
            f"{state.not_started} runs not started before the stop-by time: "
            "the next call resumes them."
        )
    if state.failed:
        grid.log(
            f"{len(state.failed)} runs failed (see {grid.out / 'errors.log'}): "
            "the next call runs them again."
        )


def _drop(state: _State, bar) -> None:
    """A run that will not run this time leaves the count (and the bar's total)."""
    state.total -= 1
    bar.total = max(bar.total - 1, bar.n)
    bar.refresh()


def _submit(state: _State, executor, handle, bar, n_todo: int) -> None:
    """Start queued runs while the executor has room (a matched run waits for its pair)."""
    grid, i = state.grid, 0
    while i < len(state.queue) and len(state.inflight) < executor.capacity:
        run = state.queue[i]
        decision = state.start(run)
        if decision.action == "wait":
            i += 1
            continue
        state.queue.pop(i)
        state.numbered += 1
        label = f"[{state.numbered}/{n_todo}] {grid.protocol} {run.label()}"
        if decision.action == "copy":
            _write_equal_to_plain(state, run, label, decision.rows, bar)
            continue
        if decision.action == "skip":
            grid.log(f"{label}: skipped, its paired Stage 1 run is not in {grid.csv} yet.")
            _drop(state, bar)
            continue
        arm = {"model": run.model, "pretrain": run.arm.value, "stage1_data": run.stage1_data}
        why = (
            too_late(
                read_results(grid.csv),
                grid.deadline,
                dataset=grid.name,
                protocol=grid.protocol,
                budget=grid.budget,
                label_fraction=run.label_fraction,
                **arm,
            )
            if grid.deadline
            else None
        )
        if why:
            grid.log(f"{label}: not started ({why}).")
            state.not_started += 1
            _drop(state, bar)
            continue
        caps = decision.caps
        if run.arm is Arm.MATCHED:
            label += f" ({caps['max_epochs']} epochs)"
        folder = grid.checkpoint_dir(run)
        grid.log(label + (" ... (resumes its checkpoint)" if folder.is_dir() else " ..."))
        task = FitTask(
            run=run,
            protocol=grid.protocol,
            name=grid.name,
            sfreq=grid.sfreq,
            grid_shape=grid.grid_shape,
            budget=grid.budget,
            device=grid.device,
            caps=caps,
            fit_params=grid.fit_params,
            threads=grid.threads,
            checkpoint_dir=None if run.arm is Arm.ANCHOR else str(folder),
            subjects=grid.subjects,
        )
        # the clock starts before submit: the serial executor fits inside it
        start = time.perf_counter()
        future = executor.submit(fit_run, task, handle)
        state.inflight[future] = (run, caps, label, start)


def _collect(state: _State, future, bar) -> None:
    """Write a finished fit's rows (or log its failure)."""
    grid = state.grid
    run, caps, label, start = state.inflight.pop(future)
    try:
        rows, prov = future.result()
    except Exception as err:
        if grid.raise_errors:
            raise
        state.failed.add(run)
        with open(grid.out / "errors.log", "a") as fh:
            fh.write(f"{label}\n{''.join(traceback.format_exception(err))}\n")
        grid.log(f"{label}\n    FAILED ({type(err).__name__}: {err}); logged to errors.log")
        _drop(state, bar)
        return
    rows = _rows(grid, run, caps, rows, prov)
    if run.arm is Arm.TLP:
        first = rows.iloc[0]
        state.epochs[grid.key(run)] = int(first["stage1_epochs"]) + int(first["stage2_epochs"])
    elif run.arm is Arm.PLAIN:
        state.plain[grid.key(run)] = rows
    state.done += 1
    state.durations.append(time.perf_counter() - start)
    if not _append(grid.csv, rows):
        grid.log(f"    {grid.csv} already holds {label}: not appended")
    else:
        # with fits running side by side, say which one this is
        prefix = f"{label}\n" if state.parallel else ""
        grid.log(prefix + _summary(rows, time.perf_counter() - start) + _eta(state))
    shutil.rmtree(grid.checkpoint_dir(run), ignore_errors=True)
    bar.update(1)


def _write_equal_to_plain(state: _State, run: Run, label: str, plain: pd.DataFrame, bar) -> None:
    """Write a compute-matched run's rows from its plain run's (see :func:`equal_to_plain`)."""
    grid = state.grid
    caps = grid.caps(run, state.epochs[grid.key(grid.paired(run))])
    rows = matched_rows(plain, caps)
    how = repeats_how(plain, caps)
    grid.log(f"{label} ({caps['max_epochs']} epochs): {how}: its rows, without a second fit")
    state.done += 1
    if not _append(grid.csv, rows):
        grid.log(f"    {grid.csv} already holds {label}: not appended")
    shutil.rmtree(grid.checkpoint_dir(run), ignore_errors=True)  # an earlier, cut-off fit
    bar.update(1)
