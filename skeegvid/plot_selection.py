"""Old home of the selection figure; the code lives in :mod:`skeegvid.selection.plot`.

Kept so that ``from skeegvid.plot_selection import plot_selection`` still works.
"""

from __future__ import annotations

from .selection.plot import plot_selection

__all__ = ["plot_selection"]
