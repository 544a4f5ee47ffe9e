"""Where a benchmark's fits run: in this process, in worker processes, or on a dask cluster.

Each run of the grid (:class:`~skeegvid.evaluation.grid.Run`) is one task,
:func:`fit_run`, which builds the run's estimator, fits it under its protocol
and returns its rows; it writes nothing but its checkpoints. The driver
(:mod:`~skeegvid.evaluation.runner`) submits the tasks to an executor and
writes every result itself:

- :class:`SerialExecutor` (``n_jobs=1``): in this process, one at a time;
- :class:`ProcessExecutor` (``n_jobs=N``): N worker processes on this machine
  (joblib's loky); a worker that dies fails its task (and the tasks then
  running beside it) and a fresh pool takes the rest;
- :class:`DaskExecutor` (``scheduler=ADDRESS``): the workers of a running
  ``dask.distributed`` cluster (the ``[dist]`` extra).

A named dataset (the local 2b export) is loaded by each worker once and kept;
arrays are sent with the tasks (to a dask cluster once, scattered).
"""

from __future__ import annotations

import concurrent.futures as cf
import os
from dataclasses import dataclass, field

import pandas as pd

from .._provenance import provenance
from .data import load_dataset
from .grid import Arm, Run, make_estimator
from .protocols import leave_one_subject_out, pooled_cross_session, within_subject
from .results import FULL, NA

__all__ = [
    "PROTOCOLS",
    "DaskExecutor",
    "FitTask",
    "ProcessExecutor",
    "SerialExecutor",
    "fit_run",
    "make_executor",
]

#: Protocol name -> protocol function.
PROTOCOLS = {
    "pooled": pooled_cross_session,
    "within": within_subject,
    "loso": leave_one_subject_out,
}

#: A worker's loaded named datasets (one at a time): key -> (X, y, metadata, name).
_LOADED: dict = {}


@dataclass(frozen=True)
class FitTask:
    """Everything one fit needs, apart from the data (sent beside it).

    Attributes
    ----------
    run : Run
    protocol : str
    name : str
        The dataset's name (the ``dataset`` column).
    sfreq : float
    grid_shape : tuple or None
    budget : str
    device : str
    caps : dict
        ``max_epochs`` and ``patience`` of this run.
    fit_params : dict
        Extra estimator parameters.
    threads : int or None
        Torch threads for the fit (None: leave the process's setting).
    checkpoint_dir : str or None
        The run's checkpoint folder (each stage checkpoints every epoch there).
    subjects : tuple or None
        The subjects a worker loads of a named dataset.
    """

    run: Run
    protocol: str
    name: str
    sfreq: float
    grid_shape: tuple | None
    budget: str
    device: str
    caps: dict
    fit_params: dict = field(default_factory=dict)
    threads: int | None = None
    checkpoint_dir: str | None = None
    subjects: tuple | None = None


def _loaded(task: FitTask, data):
    """``(X, y, metadata, name)``: as sent, or a named dataset loaded once per worker."""
    if isinstance(data, tuple | list):
        return tuple(data)
    key = (task.name, str(getattr(data, "path", "")), task.subjects)
    if key not in _LOADED:
        _LOADED.clear()  # one dataset per worker at a time: the 2b export is large
        X, y, meta, _ = load_dataset(data, None if task.subjects is None else list(task.subjects))
        _LOADED[key] = (X, y, meta, task.name)
    return _LOADED[key]


def _factory(task: FitTask):
    """``seed -> estimator`` of the task's run."""
    run = task.run

    def factory(seed):
        return make_estimator(
            run.model,
            pretrain=run.arm is Arm.TLP,
            seed=seed,
            sfreq=task.sfreq,
            budget=task.budget,
            device=task.device,
            lambda_cls=0.1 if run.lambda_cls == NA else float(run.lambda_cls),
            predictor="rope" if run.predictor == NA else run.predictor,
            objective=FULL if run.objective == NA else run.objective,
            grid_shape=task.grid_shape,
            checkpoint_dir=task.checkpoint_dir,
            **task.caps,
            **task.fit_params,
        )

    return factory


def fit_run(task: FitTask, data) -> tuple[pd.DataFrame, dict]:
    """Fit one run and return its protocol rows and the provenance of the process.

    Parameters
    ----------
    task : FitTask
    data : tuple or dataset object
        ``(X, y, metadata, name)``, or a dataset that :func:`load_dataset` reads.

    Returns
    -------
    rows : DataFrame
        The protocol's rows (:data:`~skeegvid.evaluation.protocols.RESULT_COLUMNS`).
    provenance : dict
        :func:`skeegvid._provenance.provenance` of the fitting process.
    """
    import torch

    before = torch.get_num_threads()
    if task.threads:
        torch.set_num_threads(int(task.threads))
    try:
        run = task.run
        kwargs = {
            "seeds": [run.seed],
            "model_name": run.model,
            "pretrain_label": run.arm.value,
            "verbose": False,
            "stage1_data": run.stage1_data,
            "label_fraction": float(run.label_fraction),
        }
        if task.protocol == "loso":
            kwargs["subjects"], kwargs["held_out"] = None, [run.fold]
        elif task.protocol == "within":
            kwargs["subjects"] = [run.fold]
        rows = PROTOCOLS[task.protocol](_loaded(task, data), _factory(task), **kwargs)
        return rows, provenance()
    finally:
        torch.set_num_threads(before)


# -- executors --------------------------------------------------------------------------
class SerialExecutor:
    """Run each task in this process when it is submitted (``n_jobs=1``)."""

    capacity = 1

    def put(self, data):
        """The data as tasks receive it (here: itself)."""
        return data

    def submit(self, func, *args) -> cf.Future:
        """Run ``func(*args)`` now; its result (or exception) is in the returned future."""
        future: cf.Future = cf.Future()
        try:
            future.set_result(func(*args))
        except Exception as err:  # reported by the driver, like a worker's
            future.set_exception(err)
        return future

    def wait(self, futures) -> list:
        """The finished futures among ``futures`` (all of them, here)."""
        return list(futures)

    def close(self) -> None:
        """Nothing to release."""


class ProcessExecutor(SerialExecutor):
    """Run tasks in ``n_jobs`` worker processes of this machine (joblib's loky).

    Parameters
    ----------
    n_jobs : int
    """

    def __init__(self, n_jobs: int):
        self.capacity = int(n_jobs)

    def _pool(self):
        from joblib.externals.loky import get_reusable_executor

        # a pool broken by a dead worker is replaced by a fresh one here
        self._current = get_reusable_executor(max_workers=self.capacity, timeout=3600)
        return self._current

    def submit(self, func, *args) -> cf.Future:
        """Submit ``func(*args)`` to a worker."""
        return self._pool().submit(func, *args)

    def wait(self, futures) -> list:
        """Block until one of ``futures`` finishes; return the finished ones."""
        done, _ = cf.wait(list(futures), return_when=cf.FIRST_COMPLETED)
        return list(done)

    def close(self) -> None:
        """Stop the workers (a fit still running is killed: its checkpoint stays)."""
        pool = getattr(self, "_current", None)
        if pool is not None:
            pool.shutdown(wait=False, kill_workers=True)


class DaskExecutor(SerialExecutor):
    """Run tasks on the workers of a running ``dask.distributed`` cluster.

    Parameters
    ----------
    address : str
        The scheduler's address, e.g. ``"tcp://10.0.0.5:8786"``.
    """

    def __init__(self, address: str):
        try:
            from distributed import Client
        except ImportError as err:  # pragma: no cover - the [dist] extra is installed here
            raise ImportError(
                'A dask scheduler needs dask.distributed: pip install "skeegvid[dist]".'
            ) from err
        self.client = Client(address, timeout=30)
        threads = sum(self.client.nthreads().values())
        self.capacity = max(int(threads), 1)

    def put(self, data):
        """Scatter arrays to every worker once; a named dataset is loaded there."""
        if isinstance(data, tuple):
            # one future for the whole tuple (a bare tuple would scatter its items)
            return self.client.scatter([data], broadcast=True, hash=False)[0]
        return data

    def submit(self, func, *args):
        """Submit ``func(*args)`` as one task (never merged with another: ``pure=False``)."""
        return self.client.submit(func, *args, pure=False, retries=0)

    def wait(self, futures) -> list:
        """Block until one of ``futures`` finishes; return the finished ones."""
        from distributed import wait

        done, _ = wait(list(futures), return_when="FIRST_COMPLETED")
        return list(done)

    def close(self) -> None:
        """Disconnect (the cluster keeps running)."""
        self.client.close()


def threads_per_worker(n_jobs: int) -> int:
    """Torch threads for each of ``n_jobs`` local workers: the free cores, shared.

    Parameters
    ----------
    n_jobs : int

    Returns
    -------
    int
        ``cores // n_jobs``, at least 1 (cores: those this process may run on).
    """
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - macOS and Windows
        cores = os.cpu_count() or 1
    return max(cores // int(n_jobs), 1)


def make_executor(n_jobs: int = 1, scheduler: str | None = None):
    """The executor for ``n_jobs`` local workers, or for a dask scheduler's address.

    Parameters
    ----------
    n_jobs : int, default=1
        Worker processes on this machine (1: this process); ignored with a scheduler.
    scheduler : str, optional
        A ``dask.distributed`` scheduler's address.

    Returns
    -------
    SerialExecutor, ProcessExecutor or DaskExecutor
    """
    if scheduler:
        return DaskExecutor(scheduler)
    if int(n_jobs) < 1:
        raise ValueError(f"n_jobs must be a positive integer, got {n_jobs}.")
    return SerialExecutor() if int(n_jobs) == 1 else ProcessExecutor(int(n_jobs))
