"""The compute-matched arm that needs no fit of its own (budget ``paper``).

There the matched arm keeps the plain arm's patience, so up to its cap it
trains the same network from the same seed on the same data as the plain
run, epoch for epoch. Where the plain run stopped on that patience within the
cap, the matched fit would stop at the same epoch with the same best weights.
Where the plain run went on past the cap, the matched fit stops at the cap
and restores its best epoch so far: the plain run's best epoch, if that came
by the cap. In both cases the driver writes the matched rows from the plain
run's (:func:`matched_rows`) instead of fitting it again.
"""

from __future__ import annotations

import pandas as pd

from .grid import BUDGETS, Arm
from .results import _keys

__all__ = ["equal_to_plain", "matched_rows", "plain_rows", "repeats_how"]


def plain_rows(frame: pd.DataFrame) -> dict:
    """The rows of every plain run in the file, by run key."""
    rows = frame[frame["pretrain"] == Arm.PLAIN.value]
    where: dict = {}
    for index, key in zip(rows.index, _keys(rows)):
        where.setdefault(key, []).append(index)
    return {key: rows.loc[indices] for key, indices in where.items()}


def equal_to_plain(grid, caps: dict, plain: pd.DataFrame) -> bool:
    """Whether a compute-matched fit under ``caps`` would repeat its plain run's fit.

    Both keep the plain arm's patience and train the same network from the
    same seed on the same data, so they agree epoch for epoch up to the
    matched run's cap. The matched fit then ends with the plain run's weights
    where the plain run stopped on that patience (not on its own cap) by the
    cap, or where it ran past the cap and its best epoch came by the cap
    (early stopping restores the best epoch so far at the cap).

    Parameters
    ----------
    grid : skeegvid.evaluation.driver.Grid
        The call's settings (budget and patience).
    caps : dict
        The matched run's ``max_epochs`` and ``patience``.
    plain : DataFrame
        The plain run's rows (``stage2_epochs``, ``stage2_best_epoch``,
        ``early_stopped``, ``patience``).

    Returns
    -------
    bool
    """
    if not BUDGETS[grid.budget]["matched_patience"] or caps["patience"] != grid.patience:
        return False
    first = plain.iloc[0]
    epochs, best = first["stage2_epochs"], first["stage2_best_epoch"]
    if pd.isna(epochs) or first["patience"] != grid.patience:
        return False
    cap = int(caps["max_epochs"])
    if int(epochs) <= cap:
        # as the file reads it, or as this call wrote it
        return first["early_stopped"] in (True, "True")
    return not pd.isna(best) and int(best) <= cap


def matched_rows(plain: pd.DataFrame, caps: dict) -> pd.DataFrame:
    """The rows a compute-matched fit under ``caps`` writes, from its plain run's rows.

    Only for a fit that :func:`equal_to_plain` finds would repeat the plain
    run: the scores and the restored epoch are the plain run's; the epochs
    run are the plain run's or the cap, whichever came first, and the fit
    time is the plain run's for those epochs (its mean epoch time), so the
    arm's compute stays true.

    Parameters
    ----------
    plain : DataFrame
        The plain run's rows.
    caps : dict
        The matched run's ``max_epochs`` and ``patience``.

    Returns
    -------
    DataFrame
    """
    cap = int(caps["max_epochs"])
    epochs = plain["stage2_epochs"].astype(int)
    run = epochs.clip(upper=cap)
    return plain.assign(
        pretrain=Arm.MATCHED.value,
        **caps,
        stage2_epochs=run,
        fit_time=plain["fit_time"] * run / epochs,
        hit_max_epochs=epochs >= cap,  # as a fit counts it: n_epochs_ >= max_epochs
        early_stopped=epochs < cap,
    )


def repeats_how(plain: pd.DataFrame, caps: dict) -> str:
    """For the log: how a compute-matched fit under ``caps`` would repeat its plain run."""
    first, cap = plain.iloc[0], int(caps["max_epochs"])
    epochs = int(first["stage2_epochs"])
    if epochs <= cap:
        return (
            f"the plain run stopped on the same patience at epoch {epochs}, within this cap, "
            "so this fit would repeat it epoch for epoch"
        )
    best = int(first["stage2_best_epoch"])
    return (
        f"the plain run ran {epochs} epochs on the same patience and kept epoch {best}, within "
        f"this cap, so this fit would repeat its first {cap} epochs and keep epoch {best}"
    )
