"""Sizes of the Stage 1 heads (intent branch and predictor) for a backbone.

The EEG-VID stack keeps the study's two-layer intent Transformer and RoPE
predictor. A braindecode backbone gets light heads, one layer each with a
feed-forward width of ``latent_dim``: the study's "light auxiliary
classifier" of the TLP variants (method §7): with the full heads, a light
backbone such as EEGNet would spend most of Stage 1 in its heads (the usage
guide gives the parameter counts).
"""

from __future__ import annotations

__all__ = ["HEADS", "head_kwargs"]

#: Accepted values of ``TLPPretrainer(heads=...)``.
HEADS = ("auto", "full", "light")
_LIGHT_INTENT = {"n_layers": 1}
_LIGHT_PREDICTOR = {"rope": {"n_layers": 1}, "transformer": {"n_layers": 1}}


def head_kwargs(
    heads: str,
    *,
    backbone_class: type,
    latent_dim: int,
    predictor: str,
    intent_kwargs: dict | None = None,
    predictor_kwargs: dict | None = None,
) -> tuple[dict, dict]:
    """Constructor arguments of the intent branch and of the predictor.

    Parameters
    ----------
    heads : {"auto", "full", "light"}
        ``"auto"`` is full for backbones with ``provides_latent`` (the
        EEG-VID encoder), light for the others.
    backbone_class : type
    latent_dim : int
    predictor : str
        The predictor's name (the recurrent ones are one layer already).
    intent_kwargs, predictor_kwargs : dict, optional
        The user's arguments; they override the sizes chosen here.

    Returns
    -------
    intent, predictor : dict
    """
    if heads not in HEADS:
        raise ValueError(f"heads must be one of {HEADS}, got {heads!r}.")
    if heads == "auto":
        heads = "full" if getattr(backbone_class, "provides_latent", False) else "light"
    intent, pred = {}, {}
    if heads == "light":
        intent = dict(_LIGHT_INTENT, dim_feedforward=latent_dim)
        pred = dict(_LIGHT_PREDICTOR.get(str(predictor).lower(), {}))
        if pred:
            pred["dim_feedforward"] = latent_dim
    return {**intent, **(intent_kwargs or {})}, {**pred, **(predictor_kwargs or {})}
