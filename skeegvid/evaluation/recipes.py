"""The training recipe behind a results row, named in every table of the report.

A recipe is a budget (:data:`~skeegvid.evaluation.grid.BUDGETS`): the
learning rate of each stage, the early-stopping patience and the epoch cap.
The rows record their budget, ``max_epochs`` and ``patience`` (which
``--max-epochs``/``--patience`` may override; the compute-matched arm's rows,
which record its own epoch budget, are not read for them); the learning
rates come from
the rows' ``lr_stage1``/``lr_stage2`` columns where a file has them, else
from the budget's definition.
"""

from __future__ import annotations

import pandas as pd

from .grid import BUDGETS

__all__ = ["recipe_label", "recipe_line", "recipe_spec"]


def _single(frame: pd.DataFrame, column: str):
    """The one value of ``column`` in ``frame`` (None if absent or empty); several are joined."""
    if column not in frame:
        return None
    values = pd.Series(frame[column]).dropna().astype(str)
    values = [v for v in dict.fromkeys(values) if v not in ("", "nan")]
    if not values:
        return None
    return "/".join(_num(v) for v in values)


def _num(text: str) -> str:
    """``"150.0"`` -> ``"150"``, ``"0.001"`` -> ``"1e-3"``; other text unchanged."""
    try:
        value = float(text)
    except ValueError:
        return text
    if value.is_integer() and value >= 1:
        return f"{int(value):,}"
    mantissa, exponent = f"{value:.0e}".split("e")
    return f"{mantissa}e{int(exponent)}"


def _parts(frame: pd.DataFrame, budget: str) -> tuple:
    """(lr Stage 1, lr Stage 2, patience, epoch cap) of one budget's rows, as text."""
    rows = frame[frame["budget"].astype(str) == str(budget)] if "budget" in frame else frame
    if "pretrain" in rows and (rows["pretrain"] != "matched").any():
        # the compute-matched arm records its own epoch budget (its Stage 1 run's epochs)
        rows = rows[rows["pretrain"] != "matched"]
    spec = BUDGETS.get(str(budget), {})
    lrs = spec.get("lr", (None, None))
    lr1, lr2 = (
        _single(rows, f"lr_stage{i}") or (None if lr is None else _num(str(lr)))
        for i, lr in zip((1, 2), lrs, strict=True)
    )
    patience = _single(rows, "patience") or _num(str(spec.get("patience", "?")))
    cap = _single(rows, "max_epochs") or _num(str(spec.get("max_epochs", "?")))
    return lr1, lr2, patience, cap


def recipe_spec(frame: pd.DataFrame, budget: str, *, stages: bool = False) -> str:
    """``"lr 1e-3 / 1e-3, patience 10, ≤ 150 epochs"`` for the rows of one budget.

    Parameters
    ----------
    frame : DataFrame
        Rows of a results file; those of ``budget`` are read.
    budget : str
        The budget's name (``""`` for a file that did not record one).
    stages : bool, default=False
        Name the stage of each learning rate (``"lr 1e-3 (Stage 1) / ..."``).

    Returns
    -------
    str
        The learning rate of Stage 1 / Stage 2, the patience and the epoch
        cap of its rows.
    """
    lr1, lr2, patience, cap = _parts(frame, budget)
    if stages:
        lr1, lr2 = f"{lr1} (Stage 1)", f"{lr2} (Stage 2)"
    lr = f"lr {lr1} / {lr2}" if lr1 and lr2 else "lr unrecorded"
    return f"{lr}, patience {patience}, ≤ {cap} epochs"


def recipe_label(frame: pd.DataFrame, budget: str) -> str:
    """``"cpu (lr 1e-3 / 1e-3, patience 10, ≤ 150 epochs)"``: the budget and :func:`recipe_spec`.

    Parameters
    ----------
    frame : DataFrame
        Rows of a results file.
    budget : str
        The budget's name.

    Returns
    -------
    str
    """
    return f"{budget or 'unrecorded budget'} ({recipe_spec(frame, budget)})"


def recipe_line(frame: pd.DataFrame) -> str:
    """One Markdown line naming every recipe of ``frame``, to stand above a table.

    Parameters
    ----------
    frame : DataFrame
        The rows the table shows.

    Returns
    -------
    str
        ``"Recipe `cpu`: lr 1e-3 / 1e-3 (Stage 1 / Stage 2), ..."``.
    """
    budgets = list(dict.fromkeys(frame["budget"].astype(str))) if "budget" in frame else [""]
    parts = [f"`{b or 'unrecorded budget'}`: {recipe_spec(frame, b, stages=True)}" for b in budgets]
    return ("Recipe " if len(parts) == 1 else "Recipes ") + "; ".join(parts) + "."
