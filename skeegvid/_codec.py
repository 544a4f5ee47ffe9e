"""The safe format's encoding: estimators <-> JSON-able data, tensors and arrays.

Used by :mod:`skeegvid.persistence`, which writes and reads the files.
Classes and functions are stored by reference; :func:`save` writes classes from
:data:`TRUSTED_MODULES`, and the reader imports only what the exact allow-list
of :mod:`skeegvid._allowlist` (or the caller) trusts. Networks are rebuilt by
their estimator (``est._rebuild_module()``) and get their weights from the
safetensors file, after a shape check on torch's meta device.
"""

from __future__ import annotations

import inspect
import re
import types
import warnings
from typing import Any

import numpy as np

from ._allowlist import resolve

__all__ = ["TRUSTED_MODULES", "Reader", "Writer", "references"]

#: Arrays with more elements than this go to ``arrays.safetensors``.
_INLINE_SIZE = 1024
#: Top-level packages whose classes :func:`save` writes (what :func:`load` accepts is the
#: allow-list of :mod:`skeegvid._allowlist`).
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
#: dtypes a file may give its arrays and scalars (no void, datetime or structured dtypes).
_DTYPE = re.compile(r"[<>|=]?([biufUSO])(\d{0,7})\Z")
_MAX_ITEMSIZE = 1 << 20
_DUNDER = re.compile(r"__.*\Z")


def references(data) -> list[tuple[str, str, str]]:
    """Every ``(role, module, qualname)`` a decoded manifest tree names; imports nothing.

    Roles: ``"object"`` (a class built from the file's parameters), ``"class"``
    (a class as a value), ``"function"``.
    """
    out, stack = [], [data]
    while stack:
        item = stack.pop()
        if isinstance(item, list):
            stack.extend(item)
            continue
        if not isinstance(item, dict):
            continue
        kind = item.get(_KIND)
        if kind in ("class", "function"):
            out.append((kind, item.get("module"), item.get("qualname")))
        elif kind == "object":
            cls = item.get("class")
            cls = cls if isinstance(cls, dict) else {}
            out.append(("object", cls.get("module"), cls.get("qualname")))
            stack.extend(v for k, v in item.items() if k != "class")
            continue
        stack.extend(item.values())
    return out


def _dtype(spec, *, allow_object: bool) -> np.dtype:
    match = _DTYPE.match(spec) if isinstance(spec, str) else None
    if match is None or (match.group(1) == "O" and not allow_object):
        raise ValueError(f"dtype {str(spec)[:40]!r} is not one the safe format writes.")
    dtype = np.dtype(spec)
    if dtype.itemsize > _MAX_ITEMSIZE:
        raise ValueError(f"dtype {spec!r} is too large ({dtype.itemsize} bytes per item).")
    return dtype


def _shape(shape, n_items: int) -> tuple[int, ...]:
    ok = isinstance(shape, list) and len(shape) <= 32
    ok = ok and all(type(n) is int and n >= 0 for n in shape)
    if not ok or int(np.prod(shape, dtype=object)) != n_items:
        raise ValueError(f"array shape {str(shape)[:80]} does not fit its {n_items} items.")
    return tuple(shape)


def _fields(data, name: str) -> dict:
    if not isinstance(data, dict) or not all(isinstance(k, str) for k in data):
        raise ValueError(f"{name} must be a mapping of names.")
    return data


class Reader:
    """Turns a manifest tree back into objects; every reference was checked by the caller.

    Parameters
    ----------
    weights, arrays : dict
        The safetensors contents.
    device : str or None
        Torch device of the networks.
    trusted : list, optional
        Names the caller trusts beyond the allow-list (see :mod:`skeegvid._allowlist`).
    """

    def __init__(self, weights: dict, arrays: dict, device: str | None, trusted=None):
        self.weights = weights
        self.arrays = arrays
        self.device = device
        self.trusted = trusted
        self._memo: dict[int, Any] = {}

    def decode(self, data):
        if isinstance(data, list):
            return [self.decode(v) for v in data]
        if not isinstance(data, dict):
            return data
        kind = data.get(_KIND)
        if kind == "scalar":
            value = data.get("value")
            if type(value) not in (bool, int, float, str):
                raise ValueError("a scalar's value must be a number or a string.")
            return np.array(value, dtype=_dtype(data.get("dtype"), allow_object=False))[()]
        if kind == "ndarray":
            return self._array(data)
        if kind == "tensor":
            if data.get("key") not in self.weights:
                raise ValueError(f"tensor {str(data.get('key'))[:40]!r} is not in the weights.")
            return self.weights[data["key"]].clone()
        if kind in ("class", "function"):
            return resolve(kind, data["module"], data["qualname"], self.trusted)
        if kind == "history":
            from skorch.history import History

            return History(self.decode(data["items"]))
        if kind == "tuple":
            return tuple(self.decode(v) for v in data["items"])
        if kind == "dict":
            keys, values = self.decode(data["keys"]), self.decode(data["values"])
            if not isinstance(keys, list) or not isinstance(values, list):
                raise ValueError("a dict entry needs lists of keys and values.")
            return dict(zip(keys, values, strict=True))
        if kind == "ref":
            if data.get("id") not in self._memo:
                raise ValueError(f"reference to unknown object {str(data.get('id'))[:20]}.")
            return self._memo[data["id"]]
        if kind == "object":
            return self._object(data)
        raise ValueError(f"Unknown entry in the save file: {str(data)[:200]}")

    def _array(self, data: dict) -> np.ndarray:
        if "key" in data:
            if data["key"] not in self.arrays:
                raise ValueError(f"array {str(data['key'])[:40]!r} is not in the array file.")
            return np.array(self.arrays[data["key"]])
        dtype = _dtype(data.get("dtype"), allow_object=True)
        if not isinstance(data.get("data"), list):
            raise ValueError("an inline array needs a list of data.")
        items = [self.decode(v) for v in data["data"]]
        shape = _shape(data.get("shape"), len(items))
        if dtype.kind == "O":
            arr = np.empty(len(items), dtype=object)
            arr[:] = items
            return arr.reshape(shape)
        if not all(type(v) in (bool, int, float, str) for v in items):
            raise ValueError(f"an array of dtype {dtype} holds non-numbers.")
        return np.array(items, dtype=dtype).reshape(shape)

    def _object(self, data: dict):
        from sklearn.base import BaseEstimator

        cls_ref = data.get("class")
        if not isinstance(cls_ref, dict):
            raise ValueError("an object entry needs a class.")
        cls = resolve("object", cls_ref.get("module"), cls_ref.get("qualname"), self.trusted)
        params = {k: self.decode(v) for k, v in _fields(data.get("params"), "params").items()}
        try:
            obj = cls(**params)
        except TypeError as err:  # unknown or missing parameters
            raise ValueError(f"{cls.__name__} does not take the saved parameters: {err}") from err
        self._memo[data.get("id")] = obj
        if "state" in data:
            state = _fields(data["state"], "state")
            bad = [k for k in state if not k.isidentifier() or _DUNDER.match(k)]
            if bad or not isinstance(obj, BaseEstimator):
                raise ValueError(f"{cls.__name__}: fitted state {bad or list(state)} refused.")
            obj.__dict__.update({k: self.decode(v) for k, v in state.items()})
        if self.device is not None and _is_context_estimator(obj):
            obj.device = self.device
        if "module" in data:
            if not _is_context_estimator(obj):
                raise ValueError(f"{cls.__name__} has no network to load weights into.")
            prefix = str(data["module"]["prefix"])
            state = {k[len(prefix) :]: v for k, v in self.weights.items() if k.startswith(prefix)}
            obj.module_ = _rebuild_module(obj, state)
            obj.module_.train(bool(data["module"]["training"]))
        return obj


def _shapes_fit(est, state: dict) -> None:
    """Compare the saved weights with the network's shapes, built on torch's meta device.

    Nothing is allocated, so parameters that would make a huge network are caught
    here. A network that cannot be built on the meta device is checked by the
    strict load alone.
    """
    import torch

    try:
        with torch.device("meta"), warnings.catch_warnings():
            warnings.simplefilter("ignore")  # loads into meta tensors are no-ops, and say so
            probe = est._rebuild_module()
    except Exception:  # noqa: BLE001 - some layers compute on real values at build time
        return
    expected = {k: tuple(v.shape) for k, v in probe.state_dict().items()}
    got = {k: tuple(v.shape) for k, v in state.items()}
    if expected != got:
        diff = sorted(k for k in expected.keys() | got.keys() if expected.get(k) != got.get(k))
        raise ValueError(
            f"The saved weights do not fit the {type(est).__name__} network rebuilt from the "
            f"saved parameters: {len(diff)} tensors differ in shape or presence, e.g. "
            + ", ".join(f"{k}: network {expected.get(k)}, file {got.get(k)}" for k in diff[:3])
        )


def _rebuild_module(est, state: dict):
    """Rebuild a fitted estimator's network (``est._rebuild_module()``) and load ``state``."""
    import torch

    # Building initialises weights from torch's global RNG: leave the user's alone.
    with torch.random.fork_rng(devices=[]), warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        _shapes_fit(est, state)
        module = est._rebuild_module()
    try:
        module.load_state_dict(state, strict=True)
    except RuntimeError as err:
        raise ValueError(
            f"The saved weights do not fit the {type(est).__name__} network rebuilt from the "
            f"saved parameters (was the file written with other library versions?): {err}"
        ) from err
    return module.to(torch.device(est.device))
