"""Corrupt input never becomes a decision (issue 39): timestamps, values, rate, lost windows."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from skeegvid.online import CausalPreprocessor, OnlineDecoder, OnlineWarning

from .conftest import SFREQ, WINDOW, continuous


def _feed(decoder, x, ts=None, chunk=10):
    out = []
    for pos in range(0, x.shape[1], chunk):
        out += decoder.push(x[:, pos : pos + chunk], None if ts is None else ts[pos : pos + chunk])
    return out


def _windows(out):
    return [d for d in out if d.kind == "window"]


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_timestamps_drop_the_chunk(eegvid, bad):
    decoder = OnlineDecoder(eegvid[0], sfreq=SFREQ)
    x = continuous(4)
    ts = np.arange(x.shape[1]) / SFREQ
    ts[55] = bad  # inside the chunk 50:60
    with pytest.warns(OnlineWarning, match="non-finite timestamps .* dropped"):
        out = _feed(decoder, x, ts)
    assert decoder.faults_["bad_timestamps"] == 1
    # the dropped chunk is a 10-sample gap: filled, and the windows keep their place
    assert [d.start for d in out] == [0, 64, 128, 192] and out[0].n_filled == 10
    assert decoder.n_dropped_ == 10


def test_a_huge_glitch_in_the_first_second_does_not_poison_the_stream(eegvid):
    decoder = OnlineDecoder(eegvid[0], sfreq=SFREQ)
    x = continuous(12)
    x[1, 20] = 1e200  # inside the first clipping block
    with pytest.warns(OnlineWarning, match="beyond max_abs"):
        out = _feed(decoder, x)
    assert len(out) == 12
    assert all(np.isfinite(d.proba).all() and d.label is not None for d in out)
    assert decoder.faults_["out_of_range"] == 1


@pytest.mark.parametrize("value", [1e30, 1e38])
def test_values_near_the_float32_limit_do_not_crash(eegvid, value):
    decoder = OnlineDecoder(eegvid[0], sfreq=SFREQ)
    x = continuous(4)
    x[:, 150:] = value
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", OnlineWarning)
        out = _feed(decoder, x)
    assert len(out) == 4
    assert all(d.label is None or np.isfinite(d.proba).all() for d in out)


def test_the_first_block_is_clipped():
    pre = CausalPreprocessor(1, clip_z=3.0, block_size=64)
    x = continuous(1, n_chans=1)
    x[0, 40] = 1e6
    out = pre.transform(x)
    assert out[0, 40] < 1e3 and pre.n_clipped_ >= 1
    pieces = []  # and the chunking still changes nothing
    pre.reset()
    for pos in range(0, x.shape[1], 5):
        pieces.append(pre.process(x[:, pos : pos + 5]))
    assert np.array_equal(np.concatenate(pieces, axis=1), out)


def test_a_non_finite_decision_is_flagged_not_labelled(eegvid):
    # without repair, a NaN passes the clipper and reaches the filters: their state goes NaN
    chain = CausalPreprocessor.from_pipeline(eegvid[0][:-1], 3, block_size=WINDOW)
    chain.repair = False
    decoder = OnlineDecoder(eegvid[0], sfreq=SFREQ, preprocessing=chain)
    x = continuous(8)
    x[0, 70] = np.nan
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = _feed(decoder, x)
    messages = " | ".join(str(w.message) for w in caught)
    assert "filter state went non-finite" in messages and "not finite" in messages
    flagged = [d for d in out if d.flags]
    assert flagged and all(d.label is None and "nonfinite" in d.flags for d in flagged)
    assert decoder.faults_["nonfinite"] == len(flagged) and decoder.faults_["filter_reset"] >= 1
    # the state was reset: the stream recovers
    assert out[-1].label is not None and np.isfinite(out[-1].proba).all()
    assert all(d.label is None for d in out if not np.isfinite(d.proba).all())


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_an_all_nan_stream_gives_only_flagged_decisions(eegvid, bad):
    decoder = OnlineDecoder(eegvid[0], sfreq=SFREQ, align="markers", trial_windows=2)
    decoder.add_marker(str(eegvid[2][0]), 0.0)
    x = np.full((3, 3 * WINDOW), bad)
    with pytest.warns(OnlineWarning, match="were repaired .* flagged"):
        out = _feed(decoder, x)
    windows = _windows(out)
    assert len(windows) == 2
    assert all(d.n_repaired == 3 * WINDOW and d.flags == ("repaired",) for d in windows)
    assert all(d.label is None for d in out)
    trial = [d for d in out if d.kind == "trial"][0]
    assert trial.flags == ("no valid window",) and decoder.faults_["repaired"] == 2


def test_a_few_repaired_values_are_counted_not_flagged(eegvid):
    decoder = OnlineDecoder(eegvid[0], sfreq=SFREQ)
    x = continuous(3)
    x[0, 70:75] = np.nan
    out = _feed(decoder, x)
    assert [d.n_repaired for d in out] == [0, 5, 0] and all(d.valid for d in out)


@pytest.mark.parametrize("true_rate", [128.0, 32.0])
def test_a_declared_rate_the_timestamps_contradict_is_reported(eegvid, true_rate):
    decoder = OnlineDecoder(eegvid[0], sfreq=SFREQ)
    x = continuous(8)
    ts = np.arange(x.shape[1]) / true_rate
    with pytest.warns(OnlineWarning, match=f"declares 64 Hz .* run at {true_rate:g} Hz"):
        _feed(decoder, x, ts)
    assert decoder.faults_["rate"] == 1 and decoder.measured_sfreq_ == pytest.approx(true_rate)


def test_timestamps_rounded_to_50_ms_are_not_drift(eegvid):
    decoder = OnlineDecoder(eegvid[0], sfreq=SFREQ)
    x = continuous(8)
    ts = np.round(np.arange(x.shape[1]) / SFREQ / 0.05) * 0.05
    with warnings.catch_warnings():
        warnings.simplefilter("error", OnlineWarning)
        out = _feed(decoder, x, ts)
    assert len(out) == 8 and decoder.n_dropped_ == 0


def test_one_big_push_decides_every_window(eegvid):
    decoder = OnlineDecoder(eegvid[0], sfreq=SFREQ)
    out = decoder.push(continuous(40))
    assert [d.start for d in out] == [i * WINDOW for i in range(40)]
    assert decoder.n_skipped_ == 0


def test_a_trial_at_the_edge_of_the_buffer_is_decided_in_full(eegvid):
    decoder = OnlineDecoder(eegvid[0], sfreq=SFREQ, align="markers", trial_windows=3)
    x = continuous(23)
    decoder.push(x[:, : 18 * WINDOW])  # the buffer holds the last 10 s: 8 s to 18 s
    decoder.add_marker(str(eegvid[2][0]), 8.1)
    with warnings.catch_warnings():
        warnings.simplefilter("error", OnlineWarning)
        out = decoder.push(x[:, 18 * WINDOW :])  # 5 s in one push
    assert [d.start for d in _windows(out)] == [518, 582, 646]
    assert [d.kind for d in out].count("trial") == 1 and decoder.n_skipped_ == 0


def test_a_marker_older_than_the_buffer_is_counted(eegvid):
    decoder = OnlineDecoder(eegvid[0], sfreq=SFREQ, align="markers", trial_windows=3)
    decoder.push(continuous(18))
    with pytest.warns(OnlineWarning, match="left the buffer"):
        decoder.add_marker(str(eegvid[2][0]), 7.5)
    assert decoder.faults_["late_marker"] == 1


class _FakeStream:
    """What the reader uses of a StreamLSL without acquisition thread, fed by hand."""

    _acquisition_delay = None

    def __init__(self, n_chans: int, bufsize: int):
        self._data = np.zeros((bufsize, n_chans))
        self._ts = np.zeros(bufsize)
        self.n_new_samples = 0

    def feed(self, x, ts):  # x: (n, n_chans)
        n = len(ts)
        self._data = np.roll(self._data, -n, axis=0)
        self._ts = np.roll(self._ts, -n)
        self._data[-n:], self._ts[-n:] = x[-len(self._ts) :], ts[-len(self._ts) :]
        self.n_new_samples += n

    def acquire(self):
        pass

    def get_data(self, picks=None, exclude=()):
        self.n_new_samples = 0
        return self._data.T, self._ts


@pytest.mark.parametrize("stamps", ["constant", "rounded"])
def test_the_reader_counts_samples_whatever_the_timestamps(stamps):
    from skeegvid.online.source import _Reader

    stream = _FakeStream(2, 640)
    reader = _Reader(stream)
    x = np.arange(768.0)[:, None].repeat(2, axis=1)
    t = np.arange(768) / SFREQ
    ts = np.full(768, 5.0) if stamps == "constant" else np.round(t / 0.05) * 0.05
    got = []
    for pos in range(0, 768, 12):
        stream.feed(x[pos : pos + 12], ts[pos : pos + 12])
        chunk = reader.read()
        got += [] if chunk is None else chunk[0][0].tolist()
    assert got == x[:, 0].tolist() and reader.n_lost == 0  # every sample, once


def test_the_reader_says_how_many_samples_overflowed_the_buffer():
    from skeegvid.online.source import _Reader

    stream = _FakeStream(2, 640)
    reader = _Reader(stream)
    n = 5000
    stream.feed(np.zeros((n, 2)), np.arange(n) / SFREQ)
    data, ts = reader.read()
    assert data.shape == (2, 640) and reader.n_lost == n - 640
