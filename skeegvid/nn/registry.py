"""Backbone lookup: a name, an alias or a class -> a model class.

braindecode keeps a registry of its models (``braindecode.models.util.models_dict``);
skeegvid adds short aliases (``"eegnet"``, ``"deep4"``, ...), the pre-1.0 name
``EEGNetv4`` and its own :class:`~skeegvid.nn.encoder.EEGVIDEncoder`.
braindecode is imported on first lookup.
"""

from __future__ import annotations

import difflib

from torch import nn

from .._runtime import known_warnings_hidden

__all__ = ["BACKBONE_ALIASES", "resolve_backbone_class"]

#: Short names accepted for backbones, looked up case-insensitively (keys are
#: lower-case), mapped to braindecode class names (or ``"EEGVIDEncoder"``).
#: ``EEGNetv4`` is the pre-1.0 braindecode name of ``EEGNet``.
BACKBONE_ALIASES: dict[str, str] = {
    "eegnetv4": "EEGNet",
    "eegnet": "EEGNet",
    "deep4": "Deep4Net",
    "deep4net": "Deep4Net",
    "deepconvnet": "Deep4Net",
    "shallow": "ShallowFBCSPNet",
    "shallowconvnet": "ShallowFBCSPNet",
    "shallowfbcspnet": "ShallowFBCSPNet",
    "conformer": "EEGConformer",
    "eegconformer": "EEGConformer",
    "eegvid": "EEGVIDEncoder",
    "eegvidencoder": "EEGVIDEncoder",
}


def _local_models() -> dict[str, type]:
    from .encoder import EEGVIDEncoder

    return {"EEGVIDEncoder": EEGVIDEncoder}


def _braindecode_models() -> dict[str, type]:
    with known_warnings_hidden():  # braindecode warns while importing (skeegvid._runtime)
        import braindecode.models as bd_models
        from braindecode.models.util import models_dict

    # braindecode's own registry first; then every other model class it exports
    # (some, e.g. HybridNet, are importable but not registered).
    out = dict(models_dict)
    for name in dir(bd_models):
        obj = getattr(bd_models, name, None)
        if isinstance(obj, type) and issubclass(obj, nn.Module):
            out.setdefault(name, obj)
    return out


def resolve_backbone_class(module: str | type) -> type:
    """Return the model class named by ``module``.

    Parameters
    ----------
    module : str or type
        An :class:`torch.nn.Module` subclass (returned as is), an alias of
        :data:`BACKBONE_ALIASES`, or the name of a braindecode model class
        (``braindecode.models.<name>``; case-insensitive).

    Returns
    -------
    cls : type
        The model class.

    Raises
    ------
    ValueError
        If the name matches no model; the message lists close matches.
    TypeError
        If ``module`` is neither a string nor an ``nn.Module`` subclass.
    """
    if isinstance(module, type):
        if not issubclass(module, nn.Module):
            raise TypeError(f"Backbone class {module!r} is not a torch.nn.Module subclass.")
        return module
    if not isinstance(module, str):
        raise TypeError(
            "module must be a model name, an nn.Module subclass or an nn.Module instance; "
            f"got {type(module).__name__}."
        )
    key = module.strip()
    name = BACKBONE_ALIASES.get(key.lower(), key)
    registry = {**_braindecode_models(), **_local_models()}
    if name in registry:
        return registry[name]
    by_lower = {n.lower(): n for n in registry}
    if name.lower() in by_lower:
        return registry[by_lower[name.lower()]]
    # Suggest from real names and aliases alike, compared case-insensitively.
    choices = {**by_lower, **{a: BACKBONE_ALIASES[a] for a in BACKBONE_ALIASES}}
    close = difflib.get_close_matches(key.lower(), list(choices), n=5, cutoff=0.5)
    suggestions = list(dict.fromkeys(choices[c] if c in by_lower else c for c in close))
    hint = f" Did you mean: {', '.join(suggestions)}?" if suggestions else ""
    raise ValueError(
        f"Unknown backbone {module!r}.{hint} Use an alias ({', '.join(sorted(BACKBONE_ALIASES))}), "
        "a braindecode.models class name, an nn.Module subclass or an instance."
    )
