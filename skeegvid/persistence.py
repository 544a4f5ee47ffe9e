"""Saving fitted estimators without pickle.

:func:`save` writes an estimator (a :class:`~skeegvid.TLPPretrainer`, an
:class:`~skeegvid.EEGVIDClassifier`, a :class:`~skeegvid.CandidateSelector`,
a scikit-learn ``Pipeline`` holding them, or any scikit-learn estimator whose
fitted state is made of arrays and numbers) to a folder, or a ``.zip`` file,
holding

* ``skeegvid.json``: the format and library versions, and the object tree:
  each estimator's class, its ``get_params()`` and its fitted attributes
  (``classes_`` as a typed list, ``n_chans_``, ``window_size_``, ``sfreq_``,
  ``ch_names_``, the train/validation events, the skorch history, ...);
* ``weights.safetensors``: the torch weights (``state_dict``) of every
  fitted network;
* ``arrays.safetensors``: numeric arrays too large to list in the JSON file.

:func:`load` reads it back without unpickling anything: classes are imported
by name from trusted packages only (:data:`TRUSTED_MODULES`), estimators are
built from their parameters, networks are rebuilt from the parameters and the
fitted metadata (``TLPPretrainer.build_module``, ``EEGVIDClassifier``'s Stage 2
builder) and their weights loaded with ``load_state_dict(strict=True)``. A
round trip gives identical predictions.

The skeegvid version that wrote a file is recorded; :func:`load` refuses a
file written by another major or minor version (pass ``check_version=False``
to try anyway, with a warning): architectures may change between minor
versions before 1.0, and a strict weight load would then fail.
"""

from __future__ import annotations

import importlib
import inspect
import json
import os
import types
import warnings
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "FORMAT_VERSION",
    "MANIFEST",
    "TRUSTED_MODULES",
    "VersionMismatchWarning",
    "load",
    "save",
]

#: Version of the layout written by :func:`save`.
FORMAT_VERSION = 1
#: Name of the JSON manifest inside a save folder.
MANIFEST = "skeegvid.json"
_FORMAT = "skeegvid-estimator"
_WEIGHTS = "weights.safetensors"
_ARRAYS = "arrays.safetensors"
#: Arrays with more elements than this go to ``arrays.safetensors``.
_INLINE_SIZE = 1024
#: Top-level packages whose classes :func:`load` may import and construct.
TRUSTED_MODULES = ("skeegvid", "sklearn", "braindecode", "skorch", "torch", "numpy")
_KIND = "__kind__"


class VersionMismatchWarning(UserWarning):
    """A file written by another skeegvid major/minor version was loaded anyway."""


# ----------------------------------------------------------------------------- helpers
def _major_minor(version: str) -> tuple[str, ...]:
    return tuple(str(version).split(".")[:2])


def _versions() -> dict[str, str]:
    out = {}
    for name in ("torch", "sklearn", "skorch", "braindecode", "numpy"):
        try:
            out[name] = str(importlib.import_module(name).__version__)
        except Exception:  # pragma: no cover - optional information only
            out[name] = "unknown"
    return out


def _is_trusted(module: str) -> bool:
    return module.split(".")[0] in TRUSTED_MODULES


def _class_ref(cls: type, where: str) -> dict:
    module, qualname = cls.__module__, cls.__qualname__
    if not _is_trusted(module) or "<locals>" in qualname:
        raise TypeError(
            f"{where}: class {module}.{qualname} cannot be saved in the safe format, which only "
            f"stores classes importable from {', '.join(TRUSTED_MODULES)}. Use pickle for "
            "custom classes, or replace it by a built-in one."
        )
    return {_KIND: "class", "module": module, "qualname": qualname}


def _function_ref(func, where: str) -> dict:
    module, qualname = getattr(func, "__module__", None) or "", func.__qualname__
    if (module, qualname) != ("builtins", "print") and (not _is_trusted(module) or "<" in qualname):
        raise TypeError(
            f"{where}: function {module}.{qualname} cannot be saved in the safe format, which "
            f"only stores functions importable from {', '.join(TRUSTED_MODULES)} (and print). "
            "Use pickle, or pass a built-in one."
        )
    return {_KIND: "function", "module": module, "qualname": qualname}


def _import_function(ref: dict):
    module, qualname = ref["module"], ref["qualname"]
    if (module, qualname) == ("builtins", "print"):
        return print
    obj = _import_trusted(module, qualname)
    if not callable(obj) or isinstance(obj, type):
        raise ValueError(f"{module}.{qualname} is not a function.")
    return obj


def _import_class(ref: dict) -> type:
    obj = _import_trusted(ref["module"], ref["qualname"])
    if not isinstance(obj, type):
        raise ValueError(f"{ref['module']}.{ref['qualname']} is not a class.")
    return obj


def _import_trusted(module: str, qualname: str):
    if not _is_trusted(module):
        raise ValueError(
            f"The file names {module}.{qualname}, outside the trusted packages "
            f"{TRUSTED_MODULES}; refusing to import it."
        )
    obj: Any = importlib.import_module(module)
    for part in qualname.split("."):
        obj = getattr(obj, part)
    return obj


def _init_params(obj) -> dict:
    """Constructor parameters of ``obj``: ``get_params`` or its stored __init__ arguments."""
    if hasattr(obj, "get_params"):
        return obj.get_params(deep=False)
    names = [
        p.name
        for p in inspect.signature(type(obj).__init__).parameters.values()
        if p.name != "self" and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)
    ]
    missing = [n for n in names if not hasattr(obj, n)]
    if missing:
        raise TypeError(
            f"{type(obj).__name__} does not store its constructor arguments {missing}; it "
            "cannot be saved in the safe format."
        )
    return {n: getattr(obj, n) for n in names}


def _is_context_estimator(obj) -> bool:
    from ._base import ContextEstimatorMixin

    return isinstance(obj, ContextEstimatorMixin)


# ----------------------------------------------------------------------------- writing
class _Writer:
    """Turns an object tree into JSON-able data plus tensors and arrays."""

    def __init__(self):
        self.weights: dict = {}
        self.arrays: dict[str, np.ndarray] = {}
        self._memo: dict[int, int] = {}
        self._alive: list = []  # keep encoded objects alive so that ids stay unique

    def encode(self, value, where: str):
        import torch
        from sklearn.base import BaseEstimator
        from skorch.history import History

        if value is None or type(value) in (bool, int, float, str):
            return value
        if isinstance(value, np.generic):
            return {_KIND: "scalar", "dtype": value.dtype.str, "value": value.item()}
        if isinstance(value, np.ndarray):
            return self._array(value, where)
        if isinstance(value, torch.nn.Module):
            raise TypeError(
                f"{where} is a torch module instance ({type(value).__name__}). The safe format "
                "rebuilds networks from their parameters: pass the module as a class or a name "
                "(e.g. module=braindecode.models.EEGNet or module='EEGNetv4'), or use pickle."
            )
        if isinstance(value, torch.Tensor):
            key = f"t{len(self.weights)}"
            self.weights[key] = value.detach().cpu().contiguous().clone()
            return {_KIND: "tensor", "key": key}
        if isinstance(value, type):
            return _class_ref(value, where)
        if isinstance(value, (types.FunctionType, types.BuiltinFunctionType)):
            return _function_ref(value, where)
        if isinstance(value, History):
            return {_KIND: "history", "items": self.encode(list(value), where)}
        if type(value) is list:
            return [self.encode(v, f"{where}[{i}]") for i, v in enumerate(value)]
        if type(value) is tuple:
            return {
                _KIND: "tuple",
                "items": [self.encode(v, f"{where}[{i}]") for i, v in enumerate(value)],
            }
        if isinstance(value, dict) and type(value).__module__ in ("builtins", "collections"):
            keys = list(value)
            return {
                _KIND: "dict",
                "keys": [self.encode(k, f"{where} key") for k in keys],
                "values": [self.encode(value[k], f"{where}[{k!r}]") for k in keys],
            }
        if (
            isinstance(value, BaseEstimator)
            or hasattr(value, "get_params")
            or _is_trusted(type(value).__module__)
        ):
            return self._object(value, where)
        raise TypeError(
            f"{where} has type {type(value).__module__}.{type(value).__qualname__}, which the "
            "safe format cannot store (it keeps numbers, strings, arrays, tensors, and "
            "estimators from trusted packages). Use pickle, or remove it before saving."
        )

    def _array(self, arr: np.ndarray, where: str) -> dict:
        if arr.dtype.kind in "biuf":
            arr = arr.astype(arr.dtype.newbyteorder("="), copy=False)
            if arr.size > _INLINE_SIZE:
                key = f"a{len(self.arrays)}"
                self.arrays[key] = np.ascontiguousarray(arr)
                return {_KIND: "ndarray", "key": key}
            return {
                _KIND: "ndarray",
                "dtype": arr.dtype.str,
                "shape": list(arr.shape),
                "data": arr.ravel().tolist(),
            }
        if arr.dtype.kind in "USO":
            items = [self.encode(v, f"{where} item") for v in arr.ravel().tolist()]
            return {
                _KIND: "ndarray",
                "dtype": arr.dtype.str,
                "shape": list(arr.shape),
                "data": items,
            }
        raise TypeError(f"{where}: arrays of dtype {arr.dtype} cannot be saved in the safe format.")

    def _object(self, obj, where: str) -> dict:
        if id(obj) in self._memo:
            return {_KIND: "ref", "id": self._memo[id(obj)]}
        ref = len(self._memo)
        self._memo[id(obj)] = ref
        self._alive.append(obj)
        name = type(obj).__name__
        cls = _class_ref(type(obj), where)
        params = _init_params(obj)
        out = {
            _KIND: "object",
            "id": ref,
            "class": cls,
            "params": {k: self.encode(v, f"{name}.{k}") for k, v in params.items()},
        }
        from sklearn.base import BaseEstimator

        if not isinstance(obj, BaseEstimator):
            return out  # a plain configuration object (e.g. a segmenter): parameters only
        state = {k: v for k, v in vars(obj).items() if k not in params}
        module = state.pop("module_", None) if _is_context_estimator(obj) else None
        out["state"] = {k: self.encode(v, f"{name}.{k}") for k, v in state.items()}
        if module is not None:
            prefix = f"e{ref}."
            for key, tensor in module.state_dict().items():
                self.weights[prefix + key] = tensor.detach().cpu().contiguous().clone()
            out["module"] = {"prefix": prefix, "training": bool(module.training)}
        return out


def save(estimator, path: str | os.PathLike, *, overwrite: bool = False) -> Path:
    """Save an estimator (fitted or not) without pickle.

    Parameters
    ----------
    estimator : estimator
        A skeegvid estimator, a ``Pipeline`` holding them, or another
        scikit-learn estimator whose fitted attributes are numbers, strings
        and arrays (e.g. ``LogisticRegression``, the preprocessing steps).
    path : path-like
        A folder to create, or a file name ending in ``.zip``.
    overwrite : bool, default=False
        Replace an existing save at ``path``.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    TypeError
        If part of the estimator cannot be stored safely: a backbone given
        as an ``nn.Module`` instance (pass its class or name instead),
        callbacks or other objects from outside :data:`TRUSTED_MODULES`.
    FileExistsError
        If ``path`` exists and ``overwrite`` is False.
    """
    from safetensors.numpy import save as save_arrays
    from safetensors.torch import save as save_tensors

    from ._version import __version__

    path = Path(path)
    writer = _Writer()
    tree = writer.encode(estimator, type(estimator).__name__)
    manifest = {
        "format": _FORMAT,
        "format_version": FORMAT_VERSION,
        "skeegvid_version": __version__,
        "library_versions": _versions(),
        "object": tree,
    }
    files = {
        MANIFEST: json.dumps(manifest, indent=1).encode(),
        _WEIGHTS: save_tensors(writer.weights),
        _ARRAYS: save_arrays(writer.arrays),
    }
    if path.exists() and not overwrite:
        raise FileExistsError(f"{path} exists; pass overwrite=True to replace it.")
    if path.suffix == ".zip":
        path.parent.mkdir(parents=True, exist_ok=True)
        with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as zf:
            for name, data in files.items():
                zf.writestr(name, data)
    else:
        if path.exists() and not path.is_dir():
            raise FileExistsError(f"{path} exists and is not a folder.")
        path.mkdir(parents=True, exist_ok=True)
        for name, data in files.items():
            (path / name).write_bytes(data)
    return path


# ----------------------------------------------------------------------------- reading
class _Reader:
    def __init__(self, weights: dict, arrays: dict, device: str | None):
        self.weights = weights
        self.arrays = arrays
        self.device = device
        self._memo: dict[int, Any] = {}

    def decode(self, data):
        if isinstance(data, list):
            return [self.decode(v) for v in data]
        if not isinstance(data, dict):
            return data
        kind = data.get(_KIND)
        if kind == "scalar":
            return np.array(data["value"], dtype=np.dtype(data["dtype"]))[()]
        if kind == "ndarray":
            if "key" in data:
                return np.array(self.arrays[data["key"]])
            dtype = np.dtype(data["dtype"])
            items = [self.decode(v) for v in data["data"]]
            if dtype.kind == "O":
                arr = np.empty(len(items), dtype=object)
                arr[:] = items
                return arr.reshape(data["shape"])
            return np.array(items, dtype=dtype).reshape(data["shape"])
        if kind == "tensor":
            return self.weights[data["key"]].clone()
        if kind == "class":
            return _import_class(data)
        if kind == "function":
            return _import_function(data)
        if kind == "history":
            from skorch.history import History

            return History(self.decode(data["items"]))
        if kind == "tuple":
            return tuple(self.decode(v) for v in data["items"])
        if kind == "dict":
            return dict(zip(self.decode(data["keys"]), self.decode(data["values"])))
        if kind == "ref":
            return self._memo[data["id"]]
        if kind == "object":
            return self._object(data)
        raise ValueError(f"Unknown entry in the save file: {str(data)[:200]}")

    def _object(self, data: dict):
        cls = _import_class(data["class"])
        params = {k: self.decode(v) for k, v in data["params"].items()}
        obj = cls(**params)
        self._memo[data["id"]] = obj
        if "state" in data:
            obj.__dict__.update({k: self.decode(v) for k, v in data["state"].items()})
        if self.device is not None and _is_context_estimator(obj):
            obj.device = self.device
        if "module" in data:
            prefix = data["module"]["prefix"]
            state = {k[len(prefix) :]: v for k, v in self.weights.items() if k.startswith(prefix)}
            obj.module_ = _rebuild_module(obj, state)
            obj.module_.train(data["module"]["training"])
        return obj


def _rebuild_module(est, state: dict):
    """Rebuild a fitted estimator's network from its parameters and load ``state``."""
    import torch

    from .classifier import EEGVIDClassifier
    from .pretrain import TLPPretrainer

    # Building initialises weights from torch's global RNG: leave the user's alone.
    with torch.random.fork_rng(devices=[]), warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        if isinstance(est, TLPPretrainer):
            module = est.build_module(est.n_outputs_)
        elif isinstance(est, EEGVIDClassifier):
            kept = {k: est.__dict__[k] for k in ("not_transferred_",) if k in est.__dict__}
            pre = est.pretrainer_
            module = est._build_stage2(pre.module if pre is not None else est.module, pre)
            est.__dict__.update(kept)  # the builder recomputes it; keep the saved value
        else:  # pragma: no cover - ContextEstimatorMixin has these two subclasses
            raise TypeError(f"Do not know how to rebuild the network of {type(est).__name__}.")
    try:
        module.load_state_dict(state, strict=True)
    except RuntimeError as err:
        raise ValueError(
            f"The saved weights do not fit the {type(est).__name__} network rebuilt from the "
            f"saved parameters (was the file written with other library versions?): {err}"
        ) from err
    return module.to(torch.device(est.device))


def _read_files(path: Path) -> dict[str, bytes]:
    if path.is_dir():
        if not (path / MANIFEST).is_file():
            raise FileNotFoundError(f"{path} is not a skeegvid save folder: no {MANIFEST} in it.")
        return {name: (path / name).read_bytes() for name in (MANIFEST, _WEIGHTS, _ARRAYS)}
    if not path.exists():
        raise FileNotFoundError(f"No skeegvid save at {path}.")
    if not zipfile.is_zipfile(path):
        raise ValueError(f"{path} is neither a skeegvid save folder nor a .zip file.")
    with zipfile.ZipFile(path) as zf:
        names = set(zf.namelist())
        if MANIFEST not in names:
            raise ValueError(f"{path} is not a skeegvid save file: no {MANIFEST} in it.")
        return {name: zf.read(name) for name in (MANIFEST, _WEIGHTS, _ARRAYS)}


def _check_manifest(manifest: dict, path: Path, check_version: bool) -> None:
    from ._version import __version__

    if not isinstance(manifest, dict) or manifest.get("format") != _FORMAT:
        raise ValueError(f"{path} is not a skeegvid save (its {MANIFEST} has another format).")
    if int(manifest.get("format_version", 0)) > FORMAT_VERSION:
        raise ValueError(
            f"{path} uses save format {manifest['format_version']}, newer than this skeegvid "
            f"({__version__}) reads ({FORMAT_VERSION}); upgrade skeegvid."
        )
    saved = str(manifest.get("skeegvid_version", "unknown"))
    if _major_minor(saved) != _major_minor(__version__):
        message = (
            f"{path} was written by skeegvid {saved}, this is skeegvid {__version__}: networks "
            "may differ between minor versions."
        )
        if check_version:
            raise ValueError(
                message + " Load it with the version that wrote it, or pass check_version=False "
                "to try anyway (the weights must still fit the rebuilt network exactly)."
            )
        warnings.warn(message, VersionMismatchWarning, stacklevel=3)


def load(path: str | os.PathLike, *, device: str | None = None, check_version: bool = True):
    """Load an estimator written by :func:`save`.

    Parameters
    ----------
    path : path-like
        The save folder or ``.zip`` file.
    device : str, optional
        Torch device of the loaded networks (e.g. ``"cpu"`` for a model
        trained with ``device="cuda"``); sets the estimators' ``device``
        parameter. By default, the device they were saved with.
    check_version : bool, default=True
        Raise if the file was written by another skeegvid major or minor
        version; if False, warn (:class:`VersionMismatchWarning`) and try.

    Returns
    -------
    estimator
        The estimator, with the fitted state and weights it was saved with.

    Raises
    ------
    FileNotFoundError
        If there is no save at ``path``.
    ValueError
        If the file is not a skeegvid save, is corrupt, comes from another
        version (see ``check_version``), names a class outside
        :data:`TRUSTED_MODULES`, or its weights do not fit the rebuilt network.
    """
    from safetensors.numpy import load as load_arrays
    from safetensors.torch import load as load_tensors

    path = Path(path)
    files = _read_files(path)
    try:
        manifest = json.loads(files[MANIFEST].decode())
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ValueError(f"{path}: {MANIFEST} is not valid JSON ({err}).") from err
    _check_manifest(manifest, path, check_version)
    try:
        weights = load_tensors(files[_WEIGHTS])
        arrays = load_arrays(files[_ARRAYS])
    except Exception as err:  # safetensors raises its own error types
        raise ValueError(f"{path}: the weight or array file is corrupt ({err}).") from err
    return _Reader(weights, arrays, device).decode(manifest["object"])
