"""The hostile corpus (issue 38): every crafted file is refused with a ValueError naming the
problem, before anything outside the allow-list is imported or called, and leaves no marker.

The same files go through ``skeegvid online --model``, which loads with the same checks.
"""

from __future__ import annotations

import importlib
import json
import sys
import types
import warnings

import numpy as np
import pytest
from _data import planted_trials

from skeegvid import persistence
from skeegvid.persistence import MANIFEST, get_untrusted_types, load, save

from . import hostile

FAST = dict(window_size=64, latent_dim=16, batch_size=32, verbose=0, max_epochs=1, random_state=0)


@pytest.fixture(scope="module")
def valid(tmp_path_factory):
    from skeegvid import EEGVIDClassifier

    X, y = planted_trials(n_trials=8, n_windows=2, seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        clf = EEGVIDClassifier("EEGNetv4", pretrain=False, **FAST).fit(X, y)
    return clf, X, save(clf, tmp_path_factory.mktemp("valid") / "clf")


@pytest.fixture
def imports(monkeypatch):
    """Every module the loader asks importlib for."""
    from skeegvid import _allowlist

    seen = []
    real = importlib.import_module

    def spy(name, *args, **kwargs):
        seen.append(name)
        return real(name, *args, **kwargs)

    # only the loader's own imports (not those of the libraries it then uses)
    monkeypatch.setattr(_allowlist, "importlib", types.SimpleNamespace(import_module=spy))
    return seen


def _name_cases():
    # the builders need paths; the ids are known up front
    return sorted(hostile.name_cases(hostile.Path("m"), hostile.Path("f")))


@pytest.mark.parametrize("case", _name_cases())
def test_hostile_names_are_refused_before_any_import(case, valid, tmp_path, imports):
    marker = tmp_path / "marker"
    hostile.write_pickles(tmp_path, marker)
    edit, expected = hostile.name_cases(marker, tmp_path)[case]
    path = hostile.rewrite(valid[2], tmp_path / "evil", edit)
    before = set(sys.modules)
    with pytest.raises(ValueError, match=expected) as info:
        load(path)
    assert "trusted" in str(info.value) or "refused" in str(info.value)
    assert imports == []  # refused before the loader imported anything
    assert not marker.exists()
    assert not {m for m in hostile.SENTINELS if m not in before} & set(sys.modules)
    # get_untrusted_types names the same thing, and imports nothing either
    if "dunder" not in expected and "private" not in expected and "plain" not in expected:
        assert any(expected in name for name in get_untrusted_types(path))
    assert imports == []


def test_the_sentinel_modules_are_not_imported_by_the_test_process():
    # otherwise the sys.modules check above would prove nothing
    assert not set(hostile.SENTINELS) & set(sys.modules)


def test_issue_reproduction_leaves_no_marker(valid, tmp_path):
    # issue 38, verbatim: the top-level object replaced by numpy.f2py's subprocess.Popen
    marker = tmp_path / "marker"
    evil = hostile.obj("numpy.f2py", "subprocess.Popen", args=["touch", str(marker)])
    evil["id"] = 0
    path = hostile.rewrite(valid[2], tmp_path / "model", hostile._top(evil))
    with pytest.raises(ValueError, match=r"not trusted: numpy\.f2py\.subprocess\.Popen"):
        load(path)
    assert not marker.exists()


def test_trusting_a_name_does_not_open_a_reexport(valid, tmp_path):
    # even when the user trusts the joined name, the object must be defined there
    marker = tmp_path / "marker"
    edit = hostile._top(hostile.obj("numpy.f2py", "subprocess.Popen", args=["touch", str(marker)]))
    path = hostile.rewrite(valid[2], tmp_path / "evil", edit)
    with pytest.raises(ValueError, match="walks through the module"):
        load(path, trusted=["numpy.f2py.subprocess.Popen"])
    assert not marker.exists()


def test_deep_json_is_refused_before_parsing(valid, tmp_path):
    path = hostile.deep_json(valid[2], tmp_path / "deep")
    with pytest.raises(ValueError, match=f"deeper than {persistence.MAX_DEPTH}"):
        load(path)
    with pytest.raises(ValueError, match="deeper"):
        get_untrusted_types(path)


def test_a_real_save_is_far_from_the_depth_cap(valid):
    data = (valid[2] / MANIFEST).read_bytes()
    depth = peak = 0
    for token in persistence._TOKENS.finditer(data):
        depth += {b"[": 1, b"{": 1, b"]": -1, b"}": -1}.get(token.group()[:1], 0)
        peak = max(peak, depth)
    assert 5 < peak < persistence.MAX_DEPTH // 2


def test_zip_bomb_and_entry_count(valid, tmp_path, monkeypatch):
    monkeypatch.setattr(persistence, "MAX_BYTES", 4 << 20)  # a 4 MiB cap, a 64 MiB bomb
    bomb = hostile.zip_bomb(valid[2], tmp_path / "bomb.zip", 64 << 20)
    assert bomb.stat().st_size < 1 << 20
    with pytest.raises(ValueError, match="zip bomb"):
        load(bomb)
    with pytest.raises(ValueError, match=f"over the cap of {persistence.MAX_ENTRIES}"):
        load(hostile.many_entries(valid[2], tmp_path / "many.zip"))


def test_a_folder_entry_that_is_not_a_regular_file(valid, tmp_path):
    import shutil

    shutil.copytree(valid[2], tmp_path / "odd")
    (tmp_path / "odd" / "weights.safetensors").unlink()
    (tmp_path / "odd" / "weights.safetensors").symlink_to("/dev/zero")
    with pytest.raises(ValueError, match="not regular files"):
        load(tmp_path / "odd")


def _set_state(name, value):
    return lambda m: m["object"]["state"].__setitem__(name, value)


@pytest.mark.parametrize(
    ("edit", "expected"),
    [
        # a network a million channels wide: refused on the meta device, nothing allocated
        (_set_state("n_chans_", 1_000_000), "do not fit"),
        # an inline array whose shape does not hold its data
        (
            _set_state(
                "classes_",
                {"__kind__": "ndarray", "dtype": "<i8", "shape": [10**9], "data": [0, 1]},
            ),
            "does not fit its 2 items",
        ),
        (
            _set_state(
                "classes_", {"__kind__": "ndarray", "dtype": "<V99999", "shape": [1], "data": [0]}
            ),
            "dtype",
        ),
        (_set_state("x_", {"__kind__": "tensor", "key": "nope"}), "not in the weights"),
        (_set_state("x_", {"__kind__": "ndarray", "key": "nope"}), "not in the array file"),
        (_set_state("__class__", 1), "refused"),
        (lambda m: m["object"]["params"].__setitem__("no_such_param", 1), "does not take"),
    ],
    ids=[
        "huge_network",
        "shape_vs_data",
        "void_dtype",
        "tensor_key",
        "array_key",
        "dunder_state",
        "unknown_param",
    ],
)
def test_shapes_and_contents_that_do_not_fit(valid, tmp_path, edit, expected):
    path = hostile.rewrite(valid[2], tmp_path / "bad", edit)
    with pytest.raises(ValueError, match=expected):
        load(path)


def test_the_weights_shape_check_runs_before_the_network_is_built(valid, tmp_path, monkeypatch):
    from skeegvid import EEGVIDClassifier

    built = []
    real = EEGVIDClassifier._rebuild_module

    def spy(self):
        import torch

        built.append(torch.empty(0).device.type)  # the device the build allocates on
        return real(self)

    monkeypatch.setattr(EEGVIDClassifier, "_rebuild_module", spy)
    path = hostile.rewrite(valid[2], tmp_path / "bad", _set_state("n_chans_", 1_000_000))
    with pytest.raises(ValueError, match="do not fit"):
        load(path)
    assert built == ["meta"]  # the real build never ran


def test_trusted_admits_a_listed_on_request_class(valid, tmp_path):
    from skeegvid.callbacks import TrainingCheckpoint

    clf = valid[0]
    clf.set_params(callbacks=[TrainingCheckpoint(str(tmp_path / "ckpt"))])
    try:
        path = save(clf, tmp_path / "with_ckpt")
    finally:
        clf.set_params(callbacks=None)
    assert get_untrusted_types(path) == ["skeegvid.callbacks.TrainingCheckpoint"]
    with pytest.raises(ValueError, match="TrainingCheckpoint"):
        load(path)
    for trusted in (get_untrusted_types(path), [TrainingCheckpoint]):
        loaded = load(path, trusted=trusted)
        assert isinstance(loaded.callbacks[0], TrainingCheckpoint)
        np.testing.assert_array_equal(loaded.predict_proba(valid[1]), clf.predict_proba(valid[1]))


# ----------------------------------------------------------------------------- online --model
@pytest.mark.parametrize(
    "case",
    [
        "popen_via_numpy_f2py",
        "os_system_function",
        "torch_hub_load",
        "dunder_qualname",
        "unlisted_sentinel_module",
        "numpy_load_pickle",
        "checkpoint_writes_files",
    ],
)
def test_online_model_path_refuses_the_corpus(case, valid, tmp_path, capsys):
    from skeegvid.cli import main
    from skeegvid.online.model import split_estimator

    marker = tmp_path / "marker"
    hostile.write_pickles(tmp_path, marker)
    edit, expected = hostile.name_cases(marker, tmp_path)[case]
    path = hostile.rewrite(valid[2], tmp_path / "evil", edit)
    with pytest.raises(ValueError, match=expected):
        split_estimator(str(path))
    code = main(["online", "--model", str(path), "--stream", "no-such-stream", "--timeout", "0.5"])
    err = capsys.readouterr().err
    assert code == 2 and "skeegvid online: error:" in err, err
    assert not marker.exists()


def test_online_model_path_refuses_size_attacks(valid, tmp_path, capsys):
    from skeegvid.cli import main

    cases = [
        (hostile.deep_json(valid[2], tmp_path / "deep"), "deeper than"),
        (hostile.many_entries(valid[2], tmp_path / "many.zip"), "over the cap"),
    ]
    for path, expected in cases:
        code = main(["online", "--model", str(path), "--stream", "x", "--timeout", "0.5"])
        err = capsys.readouterr().err
        assert code == 2 and expected in err, err


def test_manifest_is_json(valid):
    json.loads((valid[2] / MANIFEST).read_text())  # the corpus edits it as JSON


@pytest.mark.parametrize(
    ("module", "qualname"),
    [
        ("braindecode.models.util", "models_dict"),
        ("braindecode.models.eegnet", "os"),
        ("braindecode.models.base", "EEGModuleMixin"),
    ],
)
def test_braindecode_names_outside_the_backbone_registry_are_refused(
    module, qualname, valid, tmp_path, imports
):
    edit = hostile._param([hostile.ref("class", module, qualname)])
    path = hostile.rewrite(valid[2], tmp_path / "bd", edit)
    with pytest.raises(ValueError, match="not a braindecode model of skeegvid's backbone"):
        load(path)
    assert module not in imports  # looked up in the registry, never imported by name


def test_a_valid_save_imports_only_listed_modules(valid, imports):
    # the spy sees the loader's imports (so the empty lists above mean something)
    loaded = load(valid[2])
    allowed = {name.rpartition(".")[0] for name in persistence.TRUSTED_TYPES}
    assert imports and set(imports) <= allowed, imports
    np.testing.assert_array_equal(loaded.predict_proba(valid[1]), valid[0].predict_proba(valid[1]))
