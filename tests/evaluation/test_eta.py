"""The grid's 'time left': from the finished fits, shared by the workers."""

from skeegvid.evaluation.driver import _eta, _State


def _state(capacity, durations, total, running_since=()):
    state = object.__new__(_State)  # the estimate needs no grid
    state.capacity, state.durations = capacity, list(durations)
    state.done, state.total = len(durations), total
    state.inflight = {i: (None, None, "", start) for i, start in enumerate(running_since)}
    return state


def test_serial_time_left_is_the_mean_fit_times_the_fits_left():
    state = _state(1, [600.0, 1200.0], total=6)
    assert _eta(state, now=0.0) == "; 2 of 6 fits done, about 1.0 h left"


def test_two_workers_share_the_fits_left():
    # the first of two fits started together finishes after 1 h; the other has run 1 h too
    state = _state(2, [3600.0], total=6, running_since=[-3600.0])
    # 5 fits of 1 h left, 1 h of them already run, on 2 workers: 2 h (not 5 h)
    assert _eta(state, now=0.0) == "; 1 of 6 fits done, about 2.0 h left"


def test_the_last_fit_has_one_worker():
    state = _state(2, [1800.0, 1800.0, 1800.0], total=4)
    assert _eta(state, now=0.0) == "; 3 of 4 fits done, about 30 min left"


def test_nothing_left_says_no_time():
    assert _eta(_state(2, [10.0, 20.0], total=2), now=0.0) == "; 2 of 2 fits done"


def test_a_serial_grid_times_its_fits(tmp_path, capsys):
    # the serial executor fits inside submit: a clock started after it read 0 s
    # for every fit, and so "about 0 min left" however many fits were left
    import re

    from skeegvid.evaluation.runner import run_benchmark

    from .test_runner import _tiny_dataset

    grid = dict(models="eegnet", pretrain="no", seeds="0,1", max_epochs=2, patience=2, threads=1)
    run_benchmark(_tiny_dataset(sfreq=100.0), "pooled", out=tmp_path, verbose=True, **grid)
    err = capsys.readouterr().err
    fit, total = map(float, re.search(r"fit ([\d.]+) s.*total ([\d.]+) s; 1 of 2", err).groups())
    assert fit > 0 and total >= fit, err
