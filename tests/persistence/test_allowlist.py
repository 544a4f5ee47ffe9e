"""The allow-list names real definitions, in their roles (a moved class fails here)."""

from __future__ import annotations

import pytest

from skeegvid._allowlist import CONSTRUCT, FUNCTIONS, REFERENCE, resolve, untrusted
from skeegvid.persistence import TRUSTED_TYPES

ENTRIES = [("object", n) for n in CONSTRUCT] + [("class", n) for n in REFERENCE]
ENTRIES += [("function", n) for n in FUNCTIONS]


@pytest.mark.parametrize(("role", "name"), sorted(ENTRIES))
def test_every_entry_resolves_to_its_own_definition(role, name):
    module, _, qualname = name.rpartition(".")
    obj = resolve(role, module, qualname)
    assert f"{obj.__module__}.{obj.__qualname__}" == name


def test_roles_are_exclusive_and_listed():
    assert not CONSTRUCT & REFERENCE
    assert set(TRUSTED_TYPES) == CONSTRUCT | REFERENCE | FUNCTIONS
    # a value-only class is not one the loader may build, and the reverse
    assert untrusted([("object", "torch.optim.adamw", "AdamW")]) == ["torch.optim.adamw.AdamW"]
    assert untrusted([("class", "sklearn.pipeline", "Pipeline")]) == ["sklearn.pipeline.Pipeline"]
    assert untrusted([("class", "braindecode.models.eegnet", "EEGNet")]) == []
