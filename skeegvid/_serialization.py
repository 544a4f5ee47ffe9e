"""Pickling torch modules that use parametrizations.

braindecode's EEGNet, ATCNet, EEGNeX, … register max-norm parametrizations;
their dynamically created classes make plain ``pickle`` refuse the module
("Serialization of parametrized modules is only supported through
state_dict()"). :func:`dump_module` strips the parametrizations from a copy
(keeping the raw ``original`` tensors), records them, and
:func:`load_module` puts them back and restores the exact originals, so a
round trip gives bit-identical outputs.

Pickles from older skeegvid versions are brought up to date when they are
read (:func:`upgrade_state` for an estimator's state, :data:`_ADDED` for the
attributes a module class gained), so that the code using them stays plain.
"""

from __future__ import annotations

import copy
import io

import numpy as np
import torch
from torch import nn
from torch.nn.utils import parametrize

__all__ = ["PICKLE_FORMAT", "dump_module", "load_module", "upgrade_state"]

#: Version of the pickled module payload. 1 (no "format" key): modules may lack
#: attributes added since (:data:`_ADDED`); 2: every attribute is there.
PICKLE_FORMAT = 2
#: Attributes skeegvid's modules gained after their first release, with the
#: value that reproduces what a module pickled before then did.
_ADDED = {
    "skeegvid.nn.tlp.TLPModule": {"target_norm": None},  # raw EMA targets
    "skeegvid.nn.tlp.TLPDecoder": {"keep": True},  # the keep loss was always on
}


def upgrade_state(state: dict) -> None:
    """Bring an estimator's pickled state from an older skeegvid up to date, in place.

    A fitted estimator pickled before input scaling existed fed its windows
    as they were: it gets the identity scaling (centre 0, scale 1).
    """
    if "module_" in state and "input_center_" not in state and "n_chans_" in state:
        n_chans = int(state["n_chans_"])
        state["input_center_"], state["input_scale_"] = np.zeros(n_chans), np.ones(n_chans)


def _upgrade_module(module: nn.Module) -> None:
    for sub in module.modules():
        for name, value in _ADDED.get(
            f"{type(sub).__module__}.{type(sub).__qualname__}", {}
        ).items():
            if name not in vars(sub):
                setattr(sub, name, value)


def _parametrized(module: nn.Module):
    for path, sub in module.named_modules():
        if parametrize.is_parametrized(sub):
            for name in list(sub.parametrizations.keys()):
                yield path, sub, name


def dump_module(module: nn.Module | None) -> bytes | None:
    """Serialise a module (parametrized or not) to bytes."""
    if module is None:
        return None
    clone = copy.deepcopy(module)
    records = []
    for path, sub, name in list(_parametrized(clone)):
        plist = sub.parametrizations[name]
        originals = (
            {"original": plist.original.detach().clone()}
            if hasattr(plist, "original")
            else {
                k: v.detach().clone()
                for k, v in plist.named_parameters(recurse=False)
                if k.startswith("original")
            }
        )
        records.append((path, name, list(plist), originals))
        # The parametrized class is shared with the user's module: removing
        # the parametrization edits that class, so give the copy its own.
        cls = type(sub)
        sub.__class__ = type(cls.__name__, cls.__bases__, dict(cls.__dict__))
        parametrize.remove_parametrizations(sub, name, leave_parametrized=False)
    buffer = io.BytesIO()
    payload = {"format": PICKLE_FORMAT, "module": clone, "parametrizations": records}
    torch.save(payload, buffer)
    return buffer.getvalue()


def load_module(data: bytes | None) -> nn.Module | None:
    """Inverse of :func:`dump_module`."""
    if data is None:
        return None
    payload = torch.load(io.BytesIO(data), weights_only=False, map_location="cpu")
    module = payload["module"]
    for path, name, plist, originals in payload["parametrizations"]:
        sub = module.get_submodule(path) if path else module
        for p in plist:
            parametrize.register_parametrization(sub, name, p, unsafe=True)
        # register_parametrization may pass the tensor through right_inverse;
        # restore the exact stored originals.
        target = sub.parametrizations[name]
        with torch.no_grad():
            for key, value in originals.items():
                getattr(target, key).copy_(value)
    if payload.get("format", 1) < PICKLE_FORMAT:
        _upgrade_module(module)
    return module
