"""The benchmark's model grid: networks, anchors, budgets, arms, runs, and one run's estimator.

:func:`plan_runs` lists the grid's runs (each a :class:`Run`, one fit);
:func:`make_estimator` builds the Pipeline of one run. The runner
(:mod:`~skeegvid.evaluation.runner`) executes them.

Budgets (:data:`BUDGETS`; the paper's policy is ``"paper"``):

=========  ==========  ========  ===========  =============  =====================
budget     max_epochs  patience  lr S1 / S2   default seeds  meant for
=========  ==========  ========  ===========  =============  =====================
quick      30          10        3e-4 / 1e-4  0, 1, 2        a 2-core CPU, a first look
cpu        150         10        1e-3 / 1e-3  0 .. 4         a 2-core CPU, converged
paper      10,000      100       3e-4 / 1e-4  0 .. 4         the study's policy, on a GPU
=========  ==========  ========  ===========  =============  =====================

No budget uses a learning-rate schedule (in either stage or arm). Arms
(:class:`Arm`): plain (``"no"``), Stage 1 then Stage 2 (``"yes"``), the
compute-matched plain run (``"matched"``) and an anchor's only arm
(``"n/a"``). The compute-matched run trains the plain network for the
paired Stage 1 run's two stages' epochs together. Under ``quick`` and
``cpu`` it runs every one of those epochs (no early stopping) and restores
its best validation epoch: the committed ``cpu`` results mean that. Under
``paper`` it keeps the budget's patience (100), as the Stage 1 run's stages
do, so it is like-for-like; where its own early stop comes first, the row's
``early_stopped`` column says so.
"""

from __future__ import annotations

from collections.abc import Iterator
from enum import StrEnum
from itertools import product
from pathlib import Path
from typing import NamedTuple

from .results import FULL, NA, OBJECTIVES, fmt_lambda

__all__ = [
    "ANCHORS",
    "ARMS",
    "Arm",
    "Run",
    "BUDGETS",
    "DEFAULT_MODELS",
    "NETWORKS",
    "make_estimator",
    "plan_runs",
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

#: Training caps per budget; ``matched_patience``: the compute-matched arm keeps the
#: budget's patience (True) or runs all its epochs (False: the committed quick/cpu rows).
BUDGETS = {
    "quick": {
        "max_epochs": 30,
        "patience": 10,
        "seeds": (0, 1, 2),
        "lr": (3e-4, 1e-4),
        "matched_patience": False,
    },
    "cpu": {
        "max_epochs": 150,
        "patience": 10,
        "seeds": (0, 1, 2, 3, 4),
        "lr": (1e-3, 1e-3),
        "matched_patience": False,
    },
    "paper": {
        "max_epochs": 10_000,
        "patience": 100,
        "seeds": (0, 1, 2, 3, 4),
        "lr": (3e-4, 1e-4),
        "matched_patience": True,
    },
}


class Arm(StrEnum):
    """A run's arm, as the ``pretrain`` column writes it."""

    PLAIN = "no"
    TLP = "yes"
    MATCHED = "matched"
    ANCHOR = "n/a"


#: Values of ``run_benchmark(pretrain=...)`` -> the arms run.
ARMS = {
    "both": (Arm.PLAIN, Arm.TLP),
    "yes": (Arm.TLP,),
    "no": (Arm.PLAIN,),
    "matched": (Arm.MATCHED,),
    "all": (Arm.PLAIN, Arm.TLP, Arm.MATCHED),
}


class Run(NamedTuple):
    """One run of the grid: one fit (one seed, one fold) of one arm's configuration.

    ``lambda_cls``, ``predictor`` and ``objective`` are :data:`~skeegvid.evaluation.results.NA`
    (``"-"``) where the arm has no Stage 1; ``fold`` is ``"all"`` (pooled) or a subject.
    """

    model: str
    arm: Arm
    seed: int
    lambda_cls: str
    predictor: str
    objective: str
    stage1_data: str
    label_fraction: str
    fold: object

    def key(self, dataset: str, protocol: str, budget: str) -> tuple[str, ...]:
        """The run's :data:`~skeegvid.evaluation.results.KEY`, as strings (as the file reads)."""
        return (
            dataset,
            protocol,
            self.model,
            str(self.arm.value),
            str(self.seed),
            self.lambda_cls,
            self.predictor,
            self.objective,
            self.stage1_data,
            self.label_fraction,
            str(self.fold),
            budget,
        )

    def paired_tlp(self, lambda_cls: str, predictor: str, objective: str) -> Run:
        """The Stage 1 run whose epochs a compute-matched run trains for (same seed and fold)."""
        return self._replace(
            arm=Arm.TLP,
            lambda_cls=lambda_cls,
            predictor=predictor,
            objective=objective,
            stage1_data="train",
        )

    def label(self) -> str:
        """A short description for the log."""
        return (
            f"{self.model} pretrain={self.arm.value}"
            + (
                f" lambda_cls={self.lambda_cls} predictor={self.predictor} "
                f"objective={self.objective}"
                if self.arm is Arm.TLP
                else ""
            )
            + (f" stage1_data={self.stage1_data}" if self.stage1_data != "train" else "")
            + (f" label_fraction={self.label_fraction}" if self.label_fraction != "1" else "")
            + f" seed={self.seed}"
            + ("" if self.fold == "all" else f" subject={self.fold}")
        )


# -- runs --------------------------------------------------------------------------------
def plan_runs(
    models, pretrain, seeds, lambdas, predictors, objectives, stage1_data, fractions, folds
) -> Iterator[tuple]:
    """The grid's runs in the order they start.

    Per seed, model, fold and label fraction: the plain run, its Stage 1
    variants, then the compute-matched plain run (which trains for the first
    Stage 1 variant's epochs, so it waits for that run's result).

    Yields
    ------
    Run
        ``"-"`` (``results.NA``) fills what an arm does not have.
    """
    for seed, model, fold, frac in product(seeds, models, folds, fractions):
        if model in ANCHORS:
            yield Run(model, Arm.ANCHOR, seed, NA, NA, NA, "train", frac, fold)
            continue
        for arm in ARMS[pretrain]:
            if arm is not Arm.TLP:
                # the plain arms have no Stage 1: one run, on the training trials
                yield Run(model, arm, seed, NA, NA, NA, "train", frac, fold)
                continue
            for lam, pred, objective, data in product(lambdas, predictors, objectives, stage1_data):
                yield Run(model, Arm.TLP, seed, fmt_lambda(lam), pred, objective, data, frac, fold)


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
    objective: str = FULL,
    grid_shape=None,
    max_epochs: int | None = None,
    patience: int | None = None,
    verbose: int = 0,
    checkpoint_dir=None,
    causal: bool = False,
    **params,
):
    """The Pipeline of one benchmark run (preprocessing inside, fitted on training data).

    Parameters
    ----------
    model : str
        A key of :data:`NETWORKS` or one of :data:`ANCHORS`.
    pretrain : bool
        Run Stage 1 (a :class:`~skeegvid.TLPPretrainer`, reachable as
        ``classifier__pretrain``) before Stage 2. Ignored by the anchors.
    seed : int
        ``random_state`` of both stages (split, initialisation, shuffling).
    sfreq : float
        Sampling rate; windows are 1 s.
    budget : {"quick", "cpu", "paper"}
        See the module docstring.
    device : str
    lambda_cls : float
    predictor : {"rope", "lstm", "gru", "transformer"}
    objective : {"full", "ce"}
        Stage 1 objective: every term, or the weak-label CE alone.
    grid_shape : (int, int), optional
        Passed to :class:`~skeegvid.EEGVIDClassifier` (coordinate loss on).
    max_epochs, patience : int, optional
        Override the budget's.
    verbose : int
    checkpoint_dir : path-like, optional
        Each stage gets a :class:`~skeegvid.callbacks.TrainingCheckpoint` in
        ``<checkpoint_dir>/stage1`` or ``/stage2`` (every epoch; a refit resumes).
    causal : bool, default=False
        Causal filters in the preprocessing, as an online decoder applies them
        (see :func:`~skeegvid.preprocessing.make_preprocessing`); the benchmark's
        zero-phase filters otherwise.
    **params
        Extra parameters of either stage, given to each stage that has it
        (e.g. ``batch_size`` to both, ``heads`` to Stage 1).

    Returns
    -------
    skeegvid.pipeline.WindowPipeline
        Steps ``"preprocessing"`` and ``"classifier"``.
    """
    from ..pipeline import WindowPipeline
    from .baselines import make_csp_lda, make_ts_lr

    window = int(round(sfreq))
    if model in ANCHORS:
        make = make_ts_lr if model.startswith("tsrl") else make_csp_lda
        return make(sfreq, window_size=window if model.endswith("-win") else None)
    if model not in NETWORKS:
        raise ValueError(f"Unknown model {model!r}; choose from {list(NETWORKS) + list(ANCHORS)}.")
    check_choice("budget", budget, BUDGETS)
    check_choice("objective", objective, OBJECTIVES)
    ce_only = {"lambda_latent": 0.0, "lambda_cos": 0.0, "lambda_var": 0.0, "lambda_cov": 0.0}
    from ..classifier import EEGVIDClassifier
    from ..preprocessing import make_preprocessing
    from ..pretrain import TLPPretrainer

    lr1, lr2 = BUDGETS[budget]["lr"]
    # scaling: per-channel standardisation measured on the training events only
    common = dict(sfreq=float(sfreq), window_size=window, scaling="channel", device=device)
    common |= dict(random_state=seed, verbose=verbose)
    common["max_epochs"] = int(max_epochs or BUDGETS[budget]["max_epochs"])
    common["patience"] = int(patience or BUDGETS[budget]["patience"])
    stage1_extra, stage2_extra = _stage_params(params, checkpoint_dir)
    stage1 = pretrain and TLPPretrainer(
        NETWORKS[model],
        # explicit parameters win over the budget's
        **{"lambda_cls": float(lambda_cls), "predictor": predictor, "lr": lr1, **common}
        | (ce_only if objective == "ce" else {})
        | stage1_extra,
    )
    clf = EEGVIDClassifier(
        NETWORKS[model],
        pretrain=stage1,
        grid_shape=grid_shape,
        **{"lr": lr2, **common, **stage2_extra},
    )
    # No standardisation step here: fitted on every training trial, it would see
    # the validation events that the estimator splits off inside fit (method §2).
    preprocessing = make_preprocessing(float(sfreq), standardize=False, causal=causal)
    return WindowPipeline([("preprocessing", preprocessing), ("classifier", clf)])


def _stage_params(params: dict, checkpoint_dir) -> tuple[dict, dict]:
    """Each stage's share of ``params``; callbacks: the given ones, then the stage's checkpoint."""
    from ..classifier import EEGVIDClassifier
    from ..pretrain import TLPPretrainer

    names = set(TLPPretrainer().get_params()), set(EEGVIDClassifier().get_params())
    unknown = sorted(set(params) - names[0] - names[1])
    if unknown:
        raise ValueError(f"Unknown estimator parameters {unknown}.")
    extra = list(params.get("callbacks") or [])
    stages = []
    for stage, allowed in zip(("stage1", "stage2"), names, strict=True):
        chosen = {k: v for k, v in params.items() if k in allowed and k != "callbacks"}
        if extra or checkpoint_dir is not None:
            chosen["callbacks"] = extra + _checkpoints(checkpoint_dir, stage)
        stages.append(chosen)
    return stages[0], stages[1]


def _checkpoints(folder, stage: str) -> list:
    """``[TrainingCheckpoint(folder/stage)]``, or ``[]`` without a folder."""
    if folder is None:
        return []
    from ..callbacks import TrainingCheckpoint

    return [TrainingCheckpoint(Path(folder) / stage)]


# -- arguments ---------------------------------------------------------------------------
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


def _parse_list(text, cast=str) -> list | None:
    """``"a,b"`` -> ``["a", "b"]`` (each item through ``cast``); a list is cast; None stays."""
    if text is None or isinstance(text, list | tuple):
        return None if text is None else [cast(v) for v in text]
    return [cast(v.strip()) for v in str(text).split(",") if v.strip()]


def check_choice(name: str, value, allowed) -> None:
    """Raise a ValueError naming ``name`` if ``value`` is not one of ``allowed``."""
    if value not in allowed:
        raise ValueError(f"{name} must be one of {list(allowed)}, got {value!r}.")
