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
import json
import os
import warnings
import zipfile
from pathlib import Path

from ._codec import TRUSTED_MODULES, Reader, Writer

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
    return Reader(weights, arrays, device).decode(manifest["object"])
