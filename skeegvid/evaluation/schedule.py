"""When a benchmark run may start: the stop-by time and a run's expected duration.

``skeegvid benchmark --stop-by 19:05`` starts no run expected to end after
19:05, so a queue stops before a session or a lent machine ends instead of
losing a half-fitted run (the next call resumes the runs it skipped). A run's
expected duration is measured, not guessed: the median fit time of the latest
runs of its arm in the results file, which follow the machine it runs on.
"""

from __future__ import annotations

import time
from datetime import datetime, timedelta

import numpy as np
import pandas as pd

from .results import KEY, select_rows

__all__ = ["RECENT_RUNS", "expected_seconds", "parse_stop_by", "time_left", "too_late"]

#: How many of an arm's latest runs estimate its next one's duration (the machine may change).
RECENT_RUNS = 5


def parse_stop_by(value, *, now: datetime | None = None) -> datetime:
    """The time after which no run may end, from ``"HH:MM"``, an ISO date-time or a datetime.

    Parameters
    ----------
    value : str or datetime
        ``"19:05"`` (the next time the clock reads 19:05: today, or tomorrow
        once it has passed, as ``shutdown 19:05`` reads it; during 19:05
        itself it is now, so no run starts), an ISO date-time
        such as ``"2026-12-17T19:05"``, or a :class:`~datetime.datetime`
        (naive = local time).
    now : datetime, optional
        The current local time (default :meth:`datetime.now`).

    Returns
    -------
    datetime
        Naive, local time.

    Raises
    ------
    ValueError
        If ``value`` is not a time.
    """
    now = now or datetime.now()
    if isinstance(value, datetime):
        # an aware time is converted to local time, then compared with naive local times
        return value.astimezone().replace(tzinfo=None) if value.tzinfo else value
    text = str(value).strip()
    clock = None
    try:
        moment = datetime.fromisoformat(text)
    except ValueError:
        try:
            clock = datetime.strptime(text, "%H:%M")
        except ValueError:
            raise ValueError(
                f"stop_by={value!r} is not a time: give HH:MM or an ISO date-time, "
                "e.g. 19:05 or 2026-12-17T19:05."
            ) from None
    if clock is None:
        return parse_stop_by(moment, now=now)
    moment = now.replace(hour=clock.hour, minute=clock.minute, second=0, microsecond=0)
    if moment == now.replace(second=0, microsecond=0):
        # the minute the clock reads now is due, not tomorrow's: ``$(date +%H:%M)``
        # stops a queue at once instead of letting it run for another day
        return moment
    # a queue started at 22:30 with --stop-by 00:55 means tonight, not an error
    return moment if moment > now else moment + timedelta(days=1)


def expected_seconds(frame: pd.DataFrame, **arm) -> float | None:
    """The median fit time of the arm's latest :data:`RECENT_RUNS` runs (None if it never ran).

    ``arm`` selects the runs (dataset, protocol, model, pretrain, stage1_data,
    label_fraction, budget); a pooled run's rows (overall and per subject)
    share one fit, so runs are counted once.
    """
    if frame.empty:
        return None
    rows = select_rows(frame, **arm).dropna(subset=["fit_time"])
    rows = rows.drop_duplicates(subset=[k for k in KEY if k in rows])
    if rows.empty:
        return None
    return float(rows["fit_time"].tail(RECENT_RUNS).median())


def too_late(frame: pd.DataFrame, deadline: datetime, **arm) -> str | None:
    """Why a run of ``arm`` must not start before ``deadline`` (None: it may start).

    Parameters
    ----------
    frame : DataFrame
        The results file so far.
    deadline : datetime
        From :func:`parse_stop_by` (naive local time).
    **arm
        The run's arm, as for :func:`expected_seconds`.

    Returns
    -------
    str or None
        The reason, for the log: the time has passed, or the run is expected
        to end after it.
    """
    left = (deadline - datetime.now()).total_seconds()
    expected = expected_seconds(frame, **arm)
    if left > 0 and (expected is None or expected <= left):
        return None
    why = "" if expected is None else f", expected {expected / 60:.0f} min"
    return f"stop-by {deadline:%Y-%m-%d %H:%M}{why}"


def time_left(state, now: float | None = None) -> str:
    """``"; 3 of 10 fits done, about 2.1 h left"``: a grid's time left, from its finished fits.

    The fits left take the finished fits' mean wall time each, less what the running
    ones have already run, shared by the workers that will still have a fit (with
    two workers the first fits finish together: counting them one after the other
    would double the estimate). ``state`` is the driver's: ``done``, ``total``,
    ``durations`` (the finished fits' seconds), ``inflight`` (their start times
    last) and ``capacity``.
    """
    done, total = state.done, state.total
    now = time.perf_counter() if now is None else now
    remaining = total - done
    running = sum(now - start for *_, start in state.inflight.values())
    work = max(float(np.mean(state.durations)) * remaining - running, 0.0)
    left = work / max(min(state.capacity, remaining), 1)
    when = f"{left / 3600:.1f} h" if left >= 3600 else f"{left / 60:.0f} min"
    return f"; {done} of {total} fits done" + (f", about {when} left" if total > done else "")
