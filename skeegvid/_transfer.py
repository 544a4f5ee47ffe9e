"""What Stage 2 takes over from Stage 1: the parts it starts afresh (``reset_parts``)."""

from __future__ import annotations

import copy

__all__ = ["RESETTABLE_PARTS", "check_reset_parts", "reinitialise_parts"]

#: Parts of the Stage 1 stack (:class:`~skeegvid.nn.tlp.TLPModule`) that
#: ``EEGVIDClassifier(reset_parts=...)`` may start afresh in Stage 2.
RESETTABLE_PARTS = ("intent", "predictor")


def check_reset_parts(reset_parts) -> tuple[str, ...]:
    """``reset_parts`` as a tuple of part names; raise on an unknown one.

    Parameters
    ----------
    reset_parts : str, iterable of str or None
        One part name, several, or none (``None`` or ``()``).

    Returns
    -------
    tuple of str
    """
    parts = (reset_parts,) if isinstance(reset_parts, str) else tuple(reset_parts or ())
    unknown = [p for p in parts if p not in RESETTABLE_PARTS]
    if unknown:
        raise ValueError(
            f"reset_parts may hold {RESETTABLE_PARTS}, got {unknown!r} in {reset_parts!r}."
        )
    return parts


def reinitialise_parts(tlp, pretrainer, parts: tuple[str, ...]) -> None:
    """Replace ``parts`` of ``tlp`` (a copy of the Stage 1 stack) by fresh ones.

    Parameters
    ----------
    tlp : TLPModule
        The copy that Stage 2 fine-tunes; changed in place.
    pretrainer : TLPPretrainer
        The fitted Stage 1 whose stack ``tlp`` copies.
    parts : tuple of str
        Names from :data:`RESETTABLE_PARTS`.
    """
    if not parts:
        return
    # A stack built from the same pretrainer settings gives each part its own
    # initialisation, whatever its kind (Transformer, LSTM or GRU intent).
    fresh = copy.copy(pretrainer).build_module(pretrainer.n_outputs_)
    for part in parts:
        setattr(tlp, part, getattr(fresh, part))
