"""Where skeegvid finds data, and where it lets MNE/MOABB write."""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["DATA_ENV", "data_dir"]

#: Environment variable naming the folder that holds the real recordings.
DATA_ENV = "SKEEGVID_DATA"

#: What each known dataset folder inside the data folder holds.
_EXPECTED = {
    "bciciv2b": (
        "the BCI Competition IV 2b export: a folder 'bciciv2b' holding the 45 files "
        "B0101T.mat ... B0905E.mat (one per subject and session) and its PROVENANCE.md, "
        "which says where the files come from"
    ),
}


def _default_candidates() -> list[Path]:
    here = Path(__file__).resolve()
    # <checkout>/skeegvid/config.py -> <checkout>/../shared/data
    return [here.parents[2] / "shared" / "data", Path.cwd().parent / "shared" / "data"]


def _unique(paths: list[Path]) -> list[Path]:
    """``paths`` in order, each location once (compared after resolving)."""
    seen: set[Path] = set()
    out = []
    for path in paths:
        key = path.expanduser().resolve()
        if key not in seen:
            seen.add(key)
            out.append(path.expanduser())
    return out


def _missing_message(looked: list[Path], subfolder: str | None, source: str) -> str:
    if subfolder:
        what = _EXPECTED.get(subfolder, f"a folder '{subfolder}' inside the data folder")
    else:
        what = "the data folder, which holds one folder per dataset (e.g. 'bciciv2b')"
    return "\n".join(
        [
            f"No data folder found; looked at: {', '.join(map(str, looked))} ({source}).",
            f"Expected {what}.",
            f"Point skeegvid at the data folder with the path argument or the {DATA_ENV} "
            f"environment variable (e.g. export {DATA_ENV}=/path/to/data).",
            "skeegvid downloads nothing: the data must already be on disk.",
        ]
    )


def data_dir(path: str | os.PathLike | None = None, *, subfolder: str | None = None) -> Path:
    """Resolve the data folder.

    Looks, in order, at ``path``, the ``SKEEGVID_DATA`` environment variable,
    then ``../shared/data`` relative to the checkout (and to the working
    directory). Nothing is downloaded.

    Parameters
    ----------
    path : path-like, optional
        Explicit location; wins over everything else.
    subfolder : str, optional
        A dataset folder inside the data folder (e.g. ``"bciciv2b"``).

    Returns
    -------
    Path
        An existing folder.

    Raises
    ------
    FileNotFoundError
        Naming every distinct place that was looked at, what was expected
        there, and how to point skeegvid at the data.
    """
    if path is not None:
        candidates, source = [Path(path)], "given as the path argument"
    elif os.environ.get(DATA_ENV):
        candidates, source = [Path(os.environ[DATA_ENV])], f"from {DATA_ENV}"
    else:
        candidates = _default_candidates()
        source = f"the default ../shared/data; {DATA_ENV} is not set"
    folders = _unique([base / subfolder if subfolder else base for base in candidates])
    for folder in folders:
        if folder.is_dir():
            return folder
    raise FileNotFoundError(_missing_message(folders, subfolder, source))
