"""Old module paths that still import, with a DeprecationWarning naming the new home.

Each old module (``skeegvid.protocols``, ``skeegvid.baselines``, ...) lists
where its names live now and gets its ``__getattr__`` from :func:`moved_names`:
the names load from their new home on first use (so importing the old module
stays light), and every use warns, pointing at the caller's line.
"""

from __future__ import annotations

import importlib
import warnings
from collections.abc import Callable

__all__ = ["moved_names"]


def moved_names(old: str, homes: dict[str, str]) -> Callable[[str], object]:
    """The module ``__getattr__`` of the old module ``old``.

    Parameters
    ----------
    old : str
        The old module's full name, e.g. ``"skeegvid.protocols"``.
    homes : dict of str to str
        Each public name -> the full name of the module it lives in now.

    Returns
    -------
    callable
        ``__getattr__(name)``: warns, then returns the object from its new home.
    """

    def __getattr__(name: str):
        if name not in homes:
            raise AttributeError(f"module {old!r} has no attribute {name!r}")
        home = homes[name]
        warnings.warn(
            f"{old} is deprecated: import {name} from {home} instead "
            f"(`from {home} import {name}`).",
            DeprecationWarning,
            stacklevel=2,
        )
        return getattr(importlib.import_module(home), name)

    return __getattr__
