"""Pickling torch modules that use parametrizations.

braindecode's EEGNet, ATCNet, EEGNeX, … register max-norm parametrizations;
their dynamically created classes make plain ``pickle`` refuse the module
("Serialization of parametrized modules is only supported through
state_dict()"). :func:`dump_module` strips the parametrizations from a copy
(keeping the raw ``original`` tensors), records them, and
:func:`load_module` puts them back and restores the exact originals, so a
round trip gives bit-identical outputs.
"""

from __future__ import annotations

import copy
import io

import torch
from torch import nn
from torch.nn.utils import parametrize

__all__ = ["dump_module", "load_module"]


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
    torch.save({"module": clone, "parametrizations": records}, buffer)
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
    return module
