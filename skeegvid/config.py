"""Where skeegvid finds data, and where it lets MNE/MOABB write."""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["DATA_ENV", "data_dir"]

#: Environment variable naming the folder that holds the real recordings.
DATA_ENV = "SKEEGVID_DATA"


def _default_candidates() -> list[Path]:
    here = Path(__file__).resolve()
    # <checkout>/skeegvid/config.py -> <checkout>/../shared/data
    return [here.parents[2] / "shared" / "data", Path.cwd().parent / "shared" / "data"]


def data_dir(path: str | os.PathLike | None = None, *, subfolder: str | None = None) -> Path:
    """Resolve the data folder.

    Looks, in order, at ``path``, the ``SKEEGVID_DATA`` environment variable,
    then ``../shared/data`` relative to the checkout.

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
        Naming every place that was looked at.
    """
    if path is not None:
        candidates = [Path(path)]
    elif os.environ.get(DATA_ENV):
        candidates = [Path(os.environ[DATA_ENV])]
    else:
        candidates = _default_candidates()
    looked = []
    for base in candidates:
        folder = base / subfolder if subfolder else base
        looked.append(str(folder))
        if folder.is_dir():
            return folder
    raise FileNotFoundError(
        "No data folder found; looked at: "
        + ", ".join(looked)
        + f". Pass a path or set the {DATA_ENV} environment variable."
    )
