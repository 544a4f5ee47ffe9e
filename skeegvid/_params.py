"""Parameter checks of the estimators, run at the start of ``fit`` (never in ``__init__``)."""

from __future__ import annotations

import numpy as np

from .labels import UNLABELED
from .scaling import check_scaling

__all__ = ["check_pretrainer_params", "check_stage1_data"]


def check_pretrainer_params(est, *, selections, heads) -> None:
    """Raise a ValueError naming the first invalid parameter of a ``TLPPretrainer``.

    Parameters
    ----------
    est : TLPPretrainer
        The estimator whose parameters are checked.
    selections, heads : tuple of str
        The accepted ``selection`` and ``heads`` values.
    """
    check_scaling(est.scaling)
    if int(est.n_history) < 1:
        raise ValueError(f"n_history must be >= 1, got {est.n_history}.")
    if not 0 <= float(est.ema_decay) <= 1:
        raise ValueError(f"ema_decay must be in [0, 1], got {est.ema_decay}.")
    for name in ("lambda_latent", "lambda_cos", "lambda_cls", "lambda_var", "lambda_cov"):
        if getattr(est, name) < 0:
            raise ValueError(f"{name} must be >= 0, got {getattr(est, name)}.")
    for name, allowed in [
        ("target_norm", ("layer", None)),
        ("selection", selections),
        ("heads", heads),
    ]:
        if getattr(est, name) not in allowed:
            raise ValueError(f"{name} must be one of {allowed}, got {getattr(est, name)!r}.")


def check_stage1_data(est, counts: np.ndarray) -> None:
    """Raise a ValueError when Stage 1 cannot train on these trials.

    Parameters
    ----------
    est : TLPPretrainer
        With ``classes_`` set (empty when no trial is labelled).
    counts : ndarray of shape (n_trials,)
        Windows per trial.
    """
    if est.lambda_cls and not len(est.classes_):
        raise ValueError(
            f"lambda_cls={est.lambda_cls} but no trial is labelled (y is None or every "
            f"label is the unlabelled marker {UNLABELED}): the weak label guidance needs "
            "labels. Label some trials, or set lambda_cls=0 for pure latent prediction."
        )
    if counts.max() < 2:
        raise ValueError(
            f"Stage 1 needs trials of at least 2 windows (a history and its next window); "
            f"every trial here has {int(counts.max())} window of {est.window_size_} samples. "
            "Use longer trials or a smaller window_size."
        )
