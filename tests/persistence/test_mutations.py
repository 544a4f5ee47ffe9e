"""Mutated manifests (issue 38): every outcome is a load or a clean ValueError.

hypothesis replaces one node of a valid manifest (a type, a module, a
qualname, a kind, a number, a whole subtree) and loads the result. Nothing may
raise another exception, create the marker, import a sentinel module, or make
the loader import a module outside the allow-list.
"""

from __future__ import annotations

import importlib
import json
import os
import shutil
import sys
import tempfile
import warnings
from pathlib import Path

import pytest
from _data import planted_trials
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from skeegvid.persistence import MANIFEST, TRUSTED_TYPES, load, save

from . import hostile

MARKER = Path(tempfile.gettempdir()) / f"skeegvid-mutation-marker-{os.getpid()}"
MODULES = sorted({name.rpartition(".")[0] for name in TRUSTED_TYPES}) + [
    "os",
    "posix",
    "subprocess",
    "builtins",
    "numpy.f2py",
    "torch",
    "torch.hub",
    "sklearn",
    "skeegvid",
    "skeegvid.callbacks",
    "mailbox",
    "tabnanny",
    "__main__",
    "skeegvid._base",
    "braindecode.models.eegnet",
    "braindecode.models",
    "",
    "os.path",
]
QUALNAMES = sorted({name.rpartition(".")[2] for name in TRUSTED_TYPES}) + [
    "system",
    "Popen",
    "subprocess.Popen",
    "eval",
    "exec",
    "load",
    "hub.load",
    "__import__",
    "EEGVIDClassifier.__init__",
    "Maildir",
    "check",
    "TrainingCheckpoint",
    "EEGNet",
    "_PickledModule",
    "os.system",
    "",
    "a.b.c",
]
KINDS = [
    "object",
    "class",
    "function",
    "ndarray",
    "tensor",
    "ref",
    "dict",
    "tuple",
    "scalar",
    "history",
    "nope",
    None,
]

_json = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(2**40), 2**40)
    | st.floats(allow_nan=False)
    | st.text(max_size=8),
    lambda children: (
        st.lists(children, max_size=3) | st.dictionaries(st.text(max_size=6), children, max_size=3)
    ),
    max_leaves=8,
)
_refs = st.builds(
    lambda kind, module, qualname, extra: {
        "__kind__": kind,
        "module": module,
        "qualname": qualname,
        **extra,
    },
    st.sampled_from(KINDS),
    st.sampled_from(MODULES),
    st.sampled_from(QUALNAMES),
    st.dictionaries(
        st.sampled_from(["id", "params", "class", "key", "items", "data"]), _json, max_size=2
    ),
)
_objects = st.builds(
    lambda module, qualname, params: {
        "__kind__": "object",
        "id": 7,
        "class": {"module": module, "qualname": qualname},
        "params": params,
    },
    st.sampled_from(MODULES),
    st.sampled_from(QUALNAMES),
    st.dictionaries(st.text(max_size=6), _json, max_size=2)
    | st.sampled_from(
        [
            {"args": ["touch", str(MARKER)]},
            {"command": f"touch {MARKER}"},
            {"source": f"open({str(MARKER)!r}, 'w')"},
            {"dirname": str(MARKER)},
        ]
    ),
)
_values = st.one_of(
    _json, _refs, _objects, st.sampled_from(KINDS + MODULES + QUALNAMES), st.integers(-3, 10**9)
)


def _paths(node, prefix=()):
    yield prefix
    items = (
        node.items()
        if isinstance(node, dict)
        else enumerate(node)
        if isinstance(node, list)
        else ()
    )
    for key, child in items:
        yield from _paths(child, (*prefix, key))


def _replace(tree, path, value):
    if not path:
        return value
    node = tree
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return tree


@pytest.fixture(scope="module")
def valid(tmp_path_factory):
    from skeegvid import EEGVIDClassifier

    X, y = planted_trials(n_trials=8, n_windows=2, seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        clf = EEGVIDClassifier(
            "EEGNetv4",
            pretrain=False,
            window_size=64,
            latent_dim=16,
            verbose=0,
            max_epochs=1,
            random_state=0,
        ).fit(X, y)
    path = save(clf, tmp_path_factory.mktemp("valid") / "clf")
    manifest = json.loads((path / MANIFEST).read_text())
    return path, manifest, list(_paths(manifest))


@settings(
    max_examples=50, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow]
)
@given(data=st.data())
def test_mutated_manifests_load_or_raise_value_error(valid, data):
    from skeegvid import _allowlist

    src, manifest, paths = valid
    path = data.draw(st.sampled_from(paths), label="path")
    value = data.draw(_values, label="value")
    mutated = _replace(json.loads(json.dumps(manifest)), path, value)
    before = set(sys.modules)
    seen = []
    real = importlib.import_module
    _allowlist.importlib = type(
        "spy",
        (),
        {"import_module": staticmethod(lambda name, *a: seen.append(name) or real(name, *a))},
    )
    try:
        with tempfile.TemporaryDirectory() as tmp:
            dst = Path(tmp) / "m"
            dst.mkdir()
            for name in ("weights.safetensors", "arrays.safetensors"):
                shutil.copy(src / name, dst / name)
            (dst / MANIFEST).write_text(json.dumps(mutated))
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                try:
                    load(dst)
                    event("loaded")
                except ValueError as err:
                    event(f"ValueError: {str(err)[len(str(dst)) :][:40]}")
    finally:
        _allowlist.importlib = importlib
    assert not MARKER.exists()
    assert not {m for m in hostile.SENTINELS if m not in before} & set(sys.modules)
    allowed = {name.rpartition(".")[0] for name in TRUSTED_TYPES}
    assert set(seen) <= allowed, set(seen) - allowed
