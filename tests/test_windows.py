import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from skeegvid.validation import check_trials, to_windows
from skeegvid.windows import (
    cut_events,
    event_offsets,
    event_train_val_split,
    make_contexts,
    make_windows,
)


def test_make_contexts_documented_example():
    ctx = make_contexts([4, 2])
    assert ctx.current.tolist() == [0, 1, 2, 4]
    assert ctx.history.tolist() == [[0, 0, 0, 0], [0, 0, 0, 1], [0, 0, 1, 2], [4, 4, 4, 4]]
    assert ctx.target.tolist() == [1, 2, 3, 5]
    assert ctx.event.tolist() == [0, 0, 0, 1]


def test_make_contexts_include_last_gives_one_history_per_window():
    ctx = make_contexts([4, 2], include_last=True)
    assert ctx.current.tolist() == [0, 1, 2, 3, 4, 5]
    assert ctx.history[3].tolist() == [0, 1, 2, 3]
    assert ctx.target.tolist() == [1, 2, 3, -1, 5, -1]


def test_four_window_event_gives_three_stage1_samples():
    # SPEC §2: a 4-window event (BCI IV) gives three samples, two partly padded.
    ctx = make_contexts([4])
    assert len(ctx.current) == 3
    padded = [(row == row[0]).sum() > 1 for row in ctx.history]
    assert padded == [True, True, True]  # [0000], [0001], [0012]
    assert ctx.history[2].tolist() == [0, 0, 1, 2]


@settings(max_examples=200, deadline=None)
@given(
    counts=st.lists(st.integers(min_value=0, max_value=9), min_size=1, max_size=12),
    k=st.integers(min_value=1, max_value=6),
    include_last=st.booleans(),
)
def test_contexts_never_cross_events(counts, k, include_last):
    ctx = make_contexts(counts, k, include_last=include_last)
    offsets = event_offsets(counts)
    expected = sum(counts) if include_last else sum(max(n - 1, 0) for n in counts)
    assert len(ctx.current) == expected
    assert ctx.history.shape == (expected, k)
    for h, cur, tgt, ev in zip(ctx.history, ctx.current, ctx.target, ctx.event):
        start, stop = offsets[ev], offsets[ev + 1]
        assert np.all((h >= start) & (h < stop)), "history outside its event"
        assert h[-1] == cur
        assert np.all(np.diff(h) >= 0)
        # padding (repeats) only with the event's first window
        repeated = h[:-1][np.diff(h) == 0]
        assert np.all(repeated == start)
        if tgt >= 0:
            assert tgt == cur + 1 and tgt < stop
        else:
            assert include_last and cur == stop - 1


def test_make_windows_shapes_views_and_remainder():
    X = np.arange(2 * 3 * 10, dtype=float).reshape(2, 3, 10)
    W = make_windows(X, 4)
    assert W.shape == (2, 2, 3, 4)
    np.testing.assert_array_equal(W[1, 1, 2], X[1, 2, 4:8])
    assert np.shares_memory(W, X)


def test_make_windows_too_short_raises():
    with pytest.raises(ValueError, match="shorter than one window"):
        make_windows(np.zeros((2, 3, 100)), 250)


@pytest.mark.parametrize("bad", [np.zeros((3, 10)), np.zeros((1, 2, 3, 4))])
def test_make_windows_wrong_ndim(bad):
    with pytest.raises(ValueError, match="n_trials, n_chans, n_times"):
        make_windows(bad, 2)


def test_event_split_is_by_whole_events_and_seeded():
    tr, va = event_train_val_split(50, 0.2, random_state=0)
    assert len(va) == 10 and len(tr) == 40
    assert not set(tr) & set(va)
    tr2, va2 = event_train_val_split(50, 0.2, random_state=0)
    np.testing.assert_array_equal(va, va2)
    assert not np.array_equal(va, event_train_val_split(50, 0.2, random_state=1)[1])


def test_event_split_stratified():
    y = np.repeat([0, 1], [40, 10])
    _, va = event_train_val_split(50, 0.2, random_state=0, stratify=y)
    assert (y[va] == 1).sum() == 2


def test_cut_events_variable_length():
    data = np.arange(2 * 100, dtype=float).reshape(2, 100)
    windows, counts, kept = cut_events(data, [0, 30, 95], [25, 60, 5], ["a", "b", "c"], 10)
    assert counts.tolist() == [2, 6]
    assert kept.tolist() == [0, 1]
    assert windows.shape == (8, 2, 10)
    np.testing.assert_array_equal(windows[2], data[:, 30:40])


@settings(max_examples=100, deadline=None)
@given(
    n_trials=st.integers(0, 4),
    n_chans=st.integers(0, 3),
    n_times=st.integers(0, 40),
    window=st.integers(-2, 30),
)
def test_windowing_raises_only_documented_errors(n_trials, n_chans, n_times, window):
    X = np.zeros((n_trials, n_chans, n_times), dtype=np.float32)
    try:
        arr, _ = check_trials(X, window_size=window if window > 0 else None)
        bank, counts = to_windows(arr, window)
    except ValueError as err:
        assert str(err)  # a clear message, never an IndexError
        return
    assert bank.shape == (n_trials * (n_times // window), n_chans, window)
    assert counts.sum() == len(bank)
