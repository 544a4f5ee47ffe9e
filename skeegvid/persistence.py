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

:func:`load` reads it back without unpickling anything. Every class and
function the file names must be on an exact allow-list (:data:`TRUSTED_TYPES`,
or ``trusted=`` of the caller), checked for the whole file before anything is
imported, and must resolve to an object whose own ``__module__`` and
``__qualname__`` are those names (as ``skops.io`` does; see
:func:`get_untrusted_types`). Estimators are built from their parameters,
networks are rebuilt from the parameters and the fitted metadata
(``TLPPretrainer.build_module``, ``EEGVIDClassifier``'s Stage 2 builder), their
shapes compared with the saved weights on torch's meta device, and the weights
loaded with ``load_state_dict(strict=True)``. A round trip gives identical
predictions. Sizes are capped (:data:`MAX_BYTES`, :data:`MAX_ENTRIES`,
:data:`MAX_DEPTH`): a file over a cap is refused before it is decompressed or
parsed. Every problem with a file is a ``ValueError`` naming it.

The skeegvid version that wrote a file is recorded; :func:`load` refuses a
file written by another major or minor version (pass ``check_version=False``
to try anyway, with a warning): architectures may change between minor
versions before 1.0, and a strict weight load would then fail. The layout has
its own :data:`FORMAT_VERSION`: an older layout is upgraded on load
(``_UPGRADES``), a newer one refused.
"""

from __future__ import annotations

import importlib
import json
import os
import re
import warnings
import zipfile
from pathlib import Path

from ._allowlist import CONSTRUCT, FUNCTIONS, REFERENCE, untrusted
from ._codec import TRUSTED_MODULES, Reader, Writer, references

__all__ = [
    "FORMAT_VERSION",
    "MANIFEST",
    "MAX_BYTES",
    "MAX_DEPTH",
    "MAX_ENTRIES",
    "TRUSTED_MODULES",
    "TRUSTED_TYPES",
    "VersionMismatchWarning",
    "get_untrusted_types",
    "load",
    "save",
]

#: Version of the layout written by :func:`save`. 2: every fitted estimator
#: records its input scaling (``input_center_``, ``input_scale_``).
FORMAT_VERSION = 2
#: Classes and functions :func:`load` accepts without ``trusted=`` (braindecode
#: models of skeegvid's backbone registry are accepted as backbones too).
TRUSTED_TYPES = tuple(sorted(CONSTRUCT | REFERENCE | FUNCTIONS))
#: Largest total size of a save's files, decompressed (bytes).
MAX_BYTES = 2 * 1024**3
#: Most entries a ``.zip`` save may hold (it needs 3).
MAX_ENTRIES = 16
#: Deepest nesting of lists and objects in the manifest (real saves stay below 40).
MAX_DEPTH = 100
#: Name of the JSON manifest inside a save folder.
MANIFEST = "skeegvid.json"
_FORMAT = "skeegvid-estimator"
_WEIGHTS = "weights.safetensors"
_ARRAYS = "arrays.safetensors"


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
    writer = Writer()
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


def _too_big(path: Path, total: int) -> ValueError:
    return ValueError(
        f"{path}: the save holds {total} bytes decompressed, over the cap of {MAX_BYTES} "
        "(skeegvid.persistence.MAX_BYTES); refusing to read it (a zip bomb?)."
    )


def _read_files(path: Path) -> dict[str, bytes]:
    names = (MANIFEST, _WEIGHTS, _ARRAYS)
    if path.is_dir():
        if not (path / MANIFEST).is_file():
            raise FileNotFoundError(f"{path} is not a skeegvid save folder: no {MANIFEST} in it.")
        files = [path / name for name in names]
        # Regular files only: a link to /dev/zero or a FIFO would never end.
        odd = [f.name for f in files if not f.is_file()]
        if odd:
            raise ValueError(f"{path}: {', '.join(odd)} missing or not regular files.")
        total = sum(f.stat().st_size for f in files)
        if total > MAX_BYTES:
            raise _too_big(path, total)
        return {f.name: f.read_bytes() for f in files}
    if not path.exists():
        raise FileNotFoundError(f"No skeegvid save at {path}.")
    if not zipfile.is_zipfile(path):
        raise ValueError(f"{path} is neither a skeegvid save folder nor a .zip file.")
    try:
        with zipfile.ZipFile(path) as zf:
            infos = zf.infolist()
            if len(infos) > MAX_ENTRIES:
                raise ValueError(
                    f"{path} holds {len(infos)} entries, over the cap of {MAX_ENTRIES} "
                    "(skeegvid.persistence.MAX_ENTRIES); a skeegvid save holds 3."
                )
            found = {i.filename: i for i in infos if i.filename in names}
            if MANIFEST not in found:
                raise ValueError(f"{path} is not a skeegvid save file: no {MANIFEST} in it.")
            if len(found) < len(names) or len({i.filename for i in infos}) < len(infos):
                raise ValueError(f"{path}: entries missing or repeated ({sorted(found)}).")
            # The declared sizes bound what is read: zipfile stops there and checks the CRC.
            total = sum(i.file_size for i in found.values())
            if total > MAX_BYTES:
                raise _too_big(path, total)
            return {name: zf.read(info) for name, info in found.items()}
    except (zipfile.BadZipFile, zipfile.LargeZipFile, OSError, EOFError) as err:
        raise ValueError(f"{path}: the zip file is corrupt ({err}).") from err


# A JSON string (with its escapes) or a bracket: enough to measure the nesting.
_TOKENS = re.compile(rb'"(?:[^"\\]|\\.)*"|[\[\]{}]')


def _parse_manifest(data: bytes, path: Path) -> dict:
    """The manifest, after checking its nesting depth (json would recurse into any depth)."""
    depth = 0
    for token in _TOKENS.finditer(data):
        char = token.group()[:1]
        if char in b"[{":
            depth += 1
            if depth > MAX_DEPTH:
                raise ValueError(
                    f"{path}: {MANIFEST} nests deeper than {MAX_DEPTH} levels "
                    "(skeegvid.persistence.MAX_DEPTH); refusing to parse it."
                )
        elif char in b"]}":
            depth -= 1
    try:
        manifest = json.loads(data.decode())
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError) as err:
        raise ValueError(f"{path}: {MANIFEST} is not valid JSON ({err}).") from err
    if not isinstance(manifest, dict) or manifest.get("format") != _FORMAT:
        raise ValueError(f"{path} is not a skeegvid save (its {MANIFEST} has another format).")
    if "object" not in manifest:
        raise ValueError(f"{path}: {MANIFEST} holds no object.")
    return manifest


def _check_versions(manifest: dict, path: Path, check_version: bool) -> int:
    from ._version import __version__

    version = manifest.get("format_version", 1)
    if type(version) is not int or version < 1:
        raise ValueError(f"{path}: format_version {str(version)[:20]!r} is not a version.")
    if version > FORMAT_VERSION:
        raise ValueError(
            f"{path} uses save format {version}, newer than this skeegvid ({__version__}) reads "
            f"({FORMAT_VERSION}); upgrade skeegvid."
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
    return version


def _upgrade_1(tree) -> None:
    """Format 1 -> 2: an estimator saved before input scaling existed used its input as is."""
    stack = [tree]
    while stack:
        item = stack.pop()
        if isinstance(item, list):
            stack.extend(item)
        elif isinstance(item, dict):
            state = item.get("state")
            if item.get("module") and isinstance(state, dict) and "input_center_" not in state:
                n = state.get("n_chans_")
                if type(n) is int and 0 < n <= 1 << 16:
                    for key, value in (("input_center_", 0.0), ("input_scale_", 1.0)):
                        state[key] = {
                            "__kind__": "ndarray",
                            "dtype": "<f8",
                            "shape": [n],
                            "data": [value] * n,
                        }
            stack.extend(item.values())


#: Upgrades of the manifest tree, by the format version they upgrade from.
_UPGRADES = {1: _upgrade_1}


def get_untrusted_types(path: str | os.PathLike) -> list[str]:
    """The classes and functions a save names that :func:`load` does not trust by default.

    Reads the manifest only (with the size and depth caps of :func:`load`) and
    imports nothing. Pass the names you trust to ``load(path, trusted=...)``.

    Parameters
    ----------
    path : path-like
        The save folder or ``.zip`` file.

    Returns
    -------
    list of str
        ``module.qualname`` of each untrusted class or function, sorted.

    Raises
    ------
    ValueError
        If the file is not a readable skeegvid save, or names something
        malformed (a dunder or private name, not a module path).
    """
    path = Path(path)
    manifest = _parse_manifest(_read_files(path)[MANIFEST], path)
    return untrusted(references(manifest["object"]))


def load(
    path: str | os.PathLike,
    *,
    trusted=None,
    device: str | None = None,
    check_version: bool = True,
):
    """Load an estimator written by :func:`save`.

    Parameters
    ----------
    path : path-like
        The save folder or ``.zip`` file.
    trusted : list of str or types, optional
        Classes and functions to accept beyond :data:`TRUSTED_TYPES`, as
        ``"module.qualname"`` strings (e.g. from :func:`get_untrusted_types`)
        or the objects themselves. Only for files you trust: their classes are
        imported and built from the file's parameters.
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
        If the file is not a skeegvid save, is corrupt or over a size cap,
        comes from another version (see ``check_version``), names a class or
        function that is not trusted (the message lists them), or its weights
        do not fit the rebuilt network. Nothing the file names is imported
        before every name has been checked.
    """
    from safetensors.numpy import load as load_arrays
    from safetensors.torch import load as load_tensors

    path = Path(path)
    files = _read_files(path)
    manifest = _parse_manifest(files[MANIFEST], path)
    version = _check_versions(manifest, path, check_version)
    tree = manifest["object"]
    refused = untrusted(references(tree), trusted)
    if refused:
        raise ValueError(
            f"{path} names {len(refused)} type(s) that are not trusted: {', '.join(refused)}. "
            "Nothing was imported. If you trust the file and these types, pass "
            "trusted=[...] with these names (skeegvid.persistence.get_untrusted_types lists "
            "them)."
        )
    for old in range(version, FORMAT_VERSION):
        _UPGRADES[old](tree)
    try:
        weights = load_tensors(files[_WEIGHTS])
        arrays = load_arrays(files[_ARRAYS])
    except Exception as err:  # safetensors raises its own error types
        raise ValueError(f"{path}: the weight or array file is corrupt ({err}).") from err
    try:
        return Reader(weights, arrays, device, trusted).decode(tree)
    except ValueError:
        raise
    except Exception as err:  # noqa: BLE001 - whatever a malformed tree trips, say so plainly
        raise ValueError(
            f"{path}: {MANIFEST} is malformed ({type(err).__name__}: {str(err)[:300]})."
        ) from err
