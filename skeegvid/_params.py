"""Parameter checks of the estimators, run at the start of ``fit`` (never in ``__init__``)."""

from __future__ import annotations

from .scaling import check_scaling

__all__ = ["check_pretrainer_params"]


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
