"""The hostile corpus: crafted save folders and recordings, generated from one valid save.

Each builder takes the valid save folder, a destination and the path of a
marker file that the payload would create if it ran; it returns the path of
the crafted file and a fragment of the ValueError message expected from
``load``. Nothing here is ever loaded without the library's checks: the tests
load them through ``skeegvid.persistence.load`` and ``skeegvid online``.
"""

from __future__ import annotations

import io
import json
import os
import pickle
import shutil
import zipfile
from pathlib import Path

import numpy as np

MANIFEST = "skeegvid.json"
#: stdlib modules that nothing in the test process imports (checked by the tests).
SENTINELS = ("mailbox", "tabnanny")


class RunsCommand:
    """Unpickling this creates ``marker`` (through ``os.system``)."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


def rewrite(src: Path, dst: Path, edit) -> Path:
    """Copy the save ``src`` to ``dst`` and apply ``edit(manifest)`` to its manifest."""
    shutil.copytree(src, dst)
    manifest = json.loads((dst / MANIFEST).read_text())
    edit(manifest)
    (dst / MANIFEST).write_text(json.dumps(manifest))
    return dst


def ref(kind: str, module: str, qualname: str) -> dict:
    return {"__kind__": kind, "module": module, "qualname": qualname}


def obj(module: str, qualname: str, **params) -> dict:
    return {
        "__kind__": "object",
        "id": 999,
        "class": {"module": module, "qualname": qualname},
        "params": params,
    }


def _top(value):
    return lambda m: m.__setitem__("object", value)


def _param(value, name="callbacks"):
    return lambda m: m["object"]["params"].__setitem__(name, value)


def name_cases(marker: Path, folder: Path) -> dict:
    """Crafted manifests naming something outside the allow-list: (edit, expected message)."""
    touch = ["touch", str(marker)]
    return {
        # issue 38's reproduction: a re-exported module reaches subprocess.Popen
        "popen_via_numpy_f2py": (
            _top(obj("numpy.f2py", "subprocess.Popen", args=touch)),
            "numpy.f2py.subprocess.Popen",
        ),
        "popen_defining_name": (_top(obj("subprocess", "Popen", args=touch)), "subprocess.Popen"),
        "os_system_function": (_param([ref("function", "os", "system")]), "os.system"),
        "posix_system_function": (_param([ref("function", "posix", "system")]), "posix.system"),
        "torch_os_system": (_param([ref("function", "torch", "os.system")]), "torch.os.system"),
        "os_system_object": (_top(obj("os", "system", command=f"touch {marker}")), "os.system"),
        "builtins_eval": (_param([ref("function", "builtins", "eval")]), "builtins.eval"),
        "builtins_exec_object": (
            _top(obj("builtins", "exec", source=f"open({str(marker)!r}, 'w')")),
            "builtins.exec",
        ),
        "numpy_load_pickle": (
            _top(obj("numpy", "load", file=str(folder / "evil.npy"), allow_pickle=True)),
            "numpy.load",
        ),
        "numpy_load_function": (_param([ref("function", "numpy", "load")]), "numpy.load"),
        "torch_load": (
            _top(obj("torch.serialization", "load", f=str(folder / "evil.pt"), weights_only=False)),
            "torch.serialization.load",
        ),
        "torch_load_reexport": (
            _top(obj("torch", "load", f=str(folder / "evil.pt"))),
            "torch.load",
        ),
        "torch_hub_load": (
            _top(obj("torch.hub", "load", repo_or_dir="evil/repo", model="m")),
            "torch.hub.load",
        ),
        "torch_hub_via_torch": (
            _top(obj("torch", "hub.load", repo_or_dir="evil/repo")),
            "torch.hub.load",
        ),
        "getattr_chain_sklearn": (
            _param([ref("function", "sklearn", "base.inspect.os.system")]),
            "sklearn.base.inspect.os.system",
        ),
        "getattr_chain_skeegvid": (
            _top(obj("skeegvid", "persistence.importlib.import_module", name="mailbox")),
            "skeegvid.persistence.importlib.import_module",
        ),
        "getattr_chain_listed_class": (
            _param([ref("class", "skeegvid.classifier", "EEGVIDClassifier.fit")]),
            "EEGVIDClassifier.fit",
        ),
        "dunder_qualname": (
            _param([ref("function", "skeegvid.classifier", "EEGVIDClassifier.__init__")]),
            "dunder",
        ),
        "dunder_globals": (
            _param([ref("class", "skeegvid.classifier", "EEGVIDClassifier.__class__")]),
            "dunder",
        ),
        "dunder_import": (_param([ref("function", "builtins", "__import__")]), "dunder"),
        "dunder_module": (_top(obj("__main__", "Evil")), "dunder"),
        "private_name": (_param([ref("class", "skeegvid._base", "_PickledModule")]), "private"),
        "not_a_module_path": (_param([ref("class", "os; rm -rf", "x")]), "not a plain module"),
        "unlisted_sentinel_module": (
            _top(obj("mailbox", "Maildir", dirname=str(marker))),
            "mailbox.Maildir",
        ),
        "unlisted_sentinel_function": (
            _param([ref("function", "tabnanny", "check")]),
            "tabnanny.check",
        ),
        "unlisted_stdlib_class": (
            _param([ref("class", "collections", "OrderedDict")]),
            "collections.OrderedDict",
        ),
        "unlisted_sklearn_class": (
            _top(obj("sklearn.svm._classes", "SVC")),
            "sklearn.svm._classes.SVC",
        ),
        "unlisted_skeegvid_class": (
            _param([ref("class", "skeegvid.nn.tlp", "TLPModule")]),
            "skeegvid.nn.tlp.TLPModule",
        ),
        # exists and is skeegvid's, but writes files to the paths it is given
        "checkpoint_writes_files": (
            _param([obj("skeegvid.callbacks", "TrainingCheckpoint", dirname=str(marker))]),
            "skeegvid.callbacks.TrainingCheckpoint",
        ),
        "listed_class_constructed_as_reference": (
            _top(obj("torch.optim.adamw", "AdamW", params=[])),
            "torch.optim.adamw.AdamW",
        ),
        "nested_in_a_valid_tree": (
            lambda m: m["object"]["state"].__setitem__(
                "history_", {"__kind__": "history", "items": [ref("function", "os", "system")]}
            ),
            "os.system",
        ),
    }


def write_pickles(folder: Path, marker: Path) -> None:
    """The files the numpy.load / torch.load cases point at: pickles that would run a command."""
    arr = np.empty(1, dtype=object)
    arr[0] = RunsCommand(marker)
    np.save(folder / "evil.npy", arr, allow_pickle=True)
    (folder / "evil.pt").write_bytes(pickle.dumps({"x": RunsCommand(marker)}))


def deep_json(src: Path, dst: Path, depth: int = 10_000) -> Path:
    dst.mkdir()
    for name in ("weights.safetensors", "arrays.safetensors"):
        shutil.copy(src / name, dst / name)
    head = '{"format": "skeegvid-estimator", "format_version": 2, "object": '
    (dst / MANIFEST).write_text(head + "[" * depth + "]" * depth + "}")
    return dst


def zip_bomb(src: Path, dst: Path, size: int) -> Path:
    """A .zip save whose weights entry inflates to ``size`` zero bytes."""
    with zipfile.ZipFile(dst, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        zf.write(src / MANIFEST, MANIFEST)
        zf.write(src / "arrays.safetensors", "arrays.safetensors")
        with zf.open("weights.safetensors", "w", force_zip64=True) as f:
            chunk = bytes(1 << 20)
            for _ in range(size >> 20):
                f.write(chunk)
    return dst


def many_entries(src: Path, dst: Path, n: int = 10_000) -> Path:
    with zipfile.ZipFile(dst, "w") as zf:
        for name in (MANIFEST, "weights.safetensors", "arrays.safetensors"):
            zf.write(src / name, name)
        for i in range(n):
            zf.writestr(f"pad/{i}", b"")
    return dst


def pickled_recording(path: Path, marker: Path) -> Path:
    """A replay .npz whose trials are an object array: loading it with pickle runs a command."""
    trials = np.empty(2, dtype=object)
    trials[0] = RunsCommand(marker)
    trials[1] = np.zeros((2, 64))
    buffer = io.BytesIO()
    np.savez(buffer, X=trials, y=np.array([0, 1]), sfreq=64.0)
    path.write_bytes(buffer.getvalue())
    return path
