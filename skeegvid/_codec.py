"""The safe format's encoding: estimators <-> JSON-able data, tensors and arrays.

Used by :mod:`skeegvid.persistence`, which writes and reads the files.
Classes and functions are stored by reference and imported back only from
:data:`TRUSTED_MODULES`; networks are rebuilt by their estimator
(``est._rebuild_module()``) and get their weights from the safetensors file.
"""

from __future__ import annotations

import importlib
import inspect
import types
import warnings
from typing import Any

import numpy as np

__all__ = ["TRUSTED_MODULES", "Reader", "Writer"]

#: Arrays with more elements than this go to ``arrays.safetensors``.
_INLINE_SIZE = 1024
#: Top-level packages whose classes :func:`load` may import and construct.
TRUSTED_MODULES = ("skeegvid", "sklearn", "braindecode", "skorch", "torch", "numpy")
_KIND = "__kind__"


# ----------------------------------------------------------------------------- references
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
    # Duck-typed: an estimator that can rebuild its own network. Persistence
    # imports no estimator, so the estimators can import it freely.
    return callable(getattr(type(obj), "_rebuild_module", None))


# ----------------------------------------------------------------------------- writing
class Writer:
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


# ----------------------------------------------------------------------------- reading
class Reader:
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
    """Rebuild a fitted estimator's network (``est._rebuild_module()``) and load ``state``."""
    import torch

    # Building initialises weights from torch's global RNG: leave the user's alone.
    with torch.random.fork_rng(devices=[]), warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        module = est._rebuild_module()
    try:
        module.load_state_dict(state, strict=True)
    except RuntimeError as err:
        raise ValueError(
            f"The saved weights do not fit the {type(est).__name__} network rebuilt from the "
            f"saved parameters (was the file written with other library versions?): {err}"
        ) from err
    return module.to(torch.device(est.device))
