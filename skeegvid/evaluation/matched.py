"""The compute-matched arm that needs no fit of its own (budget ``paper``).

There the matched arm keeps the plain arm's patience. Where the plain run
stopped on that patience within the matched run's cap, the matched fit would
train the same network from the same seed on the same data, epoch for epoch,
and stop at the same epoch with the same best weights: the driver writes the
plain run's rows for it instead of fitting it again.
"""

from __future__ import annotations

import pandas as pd

from .grid import BUDGETS, Arm
from .results import _keys

__all__ = ["equal_to_plain", "plain_rows"]


def plain_rows(frame: pd.DataFrame) -> dict:
    """The rows of every plain run in the file, by run key."""
    rows = frame[frame["pretrain"] == Arm.PLAIN.value]
    where: dict = {}
    for index, key in zip(rows.index, _keys(rows)):
        where.setdefault(key, []).append(index)
    return {key: rows.loc[indices] for key, indices in where.items()}


def equal_to_plain(grid, caps: dict, plain: pd.DataFrame) -> bool:
    """Whether a compute-matched fit under ``caps`` would repeat its plain run's fit.

    It does where it keeps the plain arm's patience and the plain run stopped on
    that patience (not on its own cap) by the matched run's cap: both fits then
    train the same network from the same seed on the same data, epoch for
    epoch, and stop at the same epoch with the same best weights.

    Parameters
    ----------
    grid : skeegvid.evaluation.driver.Grid
        The call's settings (budget and patience).
    caps : dict
        The matched run's ``max_epochs`` and ``patience``.
    plain : DataFrame
        The plain run's rows (``stage2_epochs``, ``early_stopped``, ``patience``).

    Returns
    -------
    bool
    """
    if not BUDGETS[grid.budget]["matched_patience"] or caps["patience"] != grid.patience:
        return False
    first = plain.iloc[0]
    epochs, stopped = first["stage2_epochs"], first["early_stopped"]
    return bool(
        not pd.isna(epochs)
        and stopped in (True, "True")  # as the file reads it, or as this call wrote it
        and int(epochs) <= int(caps["max_epochs"])
        and first["patience"] == grid.patience
    )
