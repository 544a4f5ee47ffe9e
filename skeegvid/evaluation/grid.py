"""The benchmark's model grid: networks, anchors, budgets, arms, and one run's estimator.

:func:`make_estimator` builds the Pipeline of one benchmark run (see
:mod:`~skeegvid.evaluation.runner` for the budgets and arms); the runner
loops over the grid.
"""

from __future__ import annotations

from collections.abc import Iterator
from itertools import product

from .results import FULL, NA, OBJECTIVES, _fmt_lambda

__all__ = [
    "ANCHORS",
    "ARMS",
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

#: Training caps per budget.
BUDGETS = {
    "quick": {"max_epochs": 30, "patience": 10, "seeds": (0, 1, 2), "lr": (3e-4, 1e-4)},
    "cpu": {"max_epochs": 150, "patience": 10, "seeds": (0, 1, 2, 3, 4), "lr": (1e-3, 1e-3)},
    "paper": {"max_epochs": 10_000, "patience": 100, "seeds": (0, 1, 2, 3, 4), "lr": (3e-4, 1e-4)},
}
#: Values of ``run_benchmark(pretrain=...)`` -> the arms run.
ARMS = {
    "both": ("no", "yes"),
    "yes": ("yes",),
    "no": ("no",),
    "matched": ("matched",),
    "all": ("no", "yes", "matched"),
}


# -- runs --------------------------------------------------------------------------------
def plan_runs(
    models, pretrain, seeds, lambdas, predictors, objectives, stage1_data, fractions, folds
) -> Iterator[tuple]:
    """The grid's runs in the order they run.

    Per seed, model, fold and label fraction: the plain run, its Stage 1
    variants, then the compute-matched plain run (which reads the first Stage 1
    variant's epochs from the results file, so it must come after it).

    Yields
    ------
    tuple
        ``(model, arm, seed, lambda_cls, predictor, objective, stage1_data,
        label_fraction, fold)``; ``"-"`` (``results.NA``) fills what an arm
        does not have, and an anchor's arm is ``"n/a"``.
    """
    for seed, model, fold, frac in product(seeds, models, folds, fractions):
        if model in ANCHORS:
            yield model, "n/a", seed, NA, NA, NA, "train", frac, fold
            continue
        for arm in ARMS[pretrain]:
            if arm in ("no", "matched"):
                # the plain arms have no Stage 1: one run, on the training trials
                yield model, arm, seed, NA, NA, NA, "train", frac, fold
                continue
            for lam, pred, objective, data in product(lambdas, predictors, objectives, stage1_data):
                yield model, "yes", seed, _fmt_lambda(lam), pred, objective, data, frac, fold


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
    objective : {"full", "ce"}
        Stage 1 objective: every term, or the weak-label CE alone
        (``lambda_latent = lambda_cos = lambda_var = lambda_cov = 0``).
    grid_shape : (int, int), optional
        Passed to :class:`~skeegvid.EEGVIDClassifier` (coordinate loss on).
    max_epochs, patience : int, optional
        Override the budget's.
    verbose : int
        skorch's epoch log.
    **params
        Extra parameters of :class:`~skeegvid.EEGVIDClassifier` and of the
        :class:`~skeegvid.TLPPretrainer`, each given to the estimators that
        have it (e.g. ``batch_size`` to both, ``heads`` to Stage 1).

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
    from ..classifier import EEGVIDClassifier
    from ..preprocessing import make_preprocessing
    from ..pretrain import TLPPretrainer

    caps = {
        "max_epochs": int(max_epochs or BUDGETS[budget]["max_epochs"]),
        "patience": int(patience or BUDGETS[budget]["patience"]),
    }
    lr1, lr2 = BUDGETS[budget]["lr"]
    common = dict(
        sfreq=float(sfreq),
        window_size=window,
        # per-channel standardisation measured on the training events only
        scaling="channel",
        device=device,
        random_state=seed,
        verbose=verbose,
        **caps,
    )
    stage1_names, stage2_names = (
        set(TLPPretrainer().get_params()),
        set(EEGVIDClassifier().get_params()),
    )
    unknown = sorted(set(params) - stage1_names - stage2_names)
    if unknown:
        raise ValueError(f"Unknown estimator parameters {unknown}.")
    stage1 = False
    if pretrain:
        shared = {k: v for k, v in params.items() if k in stage1_names}
        ce_only = {"lambda_latent": 0.0, "lambda_cos": 0.0, "lambda_var": 0.0, "lambda_cov": 0.0}
        stage1_params = {
            "lambda_cls": float(lambda_cls),
            "predictor": predictor,
            "lr": lr1,
            **common,
            **(ce_only if objective == "ce" else {}),
            **shared,  # explicit parameters win over the budget's
        }
        stage1 = TLPPretrainer(NETWORKS[model], **stage1_params)
    stage2_params = {k: v for k, v in params.items() if k in stage2_names}
    clf = EEGVIDClassifier(
        NETWORKS[model],
        pretrain=stage1,
        grid_shape=grid_shape,
        **{"lr": lr2, **common, **stage2_params},
    )
    # No standardisation step here: fitted on every training trial, it would see
    # the validation events that the estimator splits off inside fit (method §2).
    preprocessing = make_preprocessing(float(sfreq), standardize=False)
    return WindowPipeline([("preprocessing", preprocessing), ("classifier", clf)])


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
