"""OnlineDecoder fed with push(): windows, the encoder cache, markers, faults (no LSL)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from skeegvid.online import (
    IncrementalModel,
    OnlineDecoder,
    OnlineWarning,
    offline_reference,
    replay,
    split_estimator,
    trials_to_raw,
)
from skeegvid.online.accel import AccelerationWarning

from .conftest import SFREQ, WINDOW, continuous

#: Online (one window at a time, cached latents, traced network) vs offline (one batch,
#: every history re-encoded): float32 rounding only.
TOLERANCE = 1e-5


def _feed(decoder, x, chunk=7):
    out = []
    for pos in range(0, x.shape[1], chunk):
        out += decoder.push(x[:, pos : pos + chunk])
    return out


@pytest.mark.parametrize("model", ["eegvid", "eegnet"])
def test_incremental_model_matches_the_offline_network(model, request):
    pipe, X, _ = request.getfixturevalue(model)
    _, clf = split_estimator(pipe)
    trials = pipe[:-1].transform(X[:3])
    offline = clf.decision_function_windows(trials)
    for cache, accelerate in [(True, True), (True, False), (False, False)]:
        im = IncrementalModel(clf, cache=cache, accelerate=accelerate)
        online = []
        for trial in trials:
            im.reset()
            online += [im.step(trial[:, j * WINDOW : (j + 1) * WINDOW]) for j in range(2)]
        np.testing.assert_allclose(np.array(online), offline, atol=TOLERANCE)
    assert IncrementalModel(clf).kind == ("tlp" if model == "eegvid" else "window")


@pytest.mark.parametrize("model", ["eegvid", "eegnet"])
def test_the_network_is_traced_for_fast_inference(model, request):
    # A silent fall-back to eager inference keeps the results and loses the speed:
    # a refactor that moved a function the tracing patch targets did exactly that.
    _, clf = split_estimator(request.getfixturevalue(model)[0])
    with warnings.catch_warnings():
        warnings.simplefilter("error", AccelerationWarning)
        assert IncrementalModel(clf).accelerated


def test_a_decision_for_every_window_with_timestamps(eegvid):
    decoder = OnlineDecoder(eegvid[0], sfreq=SFREQ)
    x = continuous(5.5)
    ts = 100.0 + np.arange(x.shape[1]) / SFREQ
    out = []
    for pos in range(0, x.shape[1], 10):
        out += decoder.push(x[:, pos : pos + 10], ts[pos : pos + 10])
    assert [d.index for d in out] == [0, 1, 2, 3, 4]
    assert [d.start for d in out] == [0, 64, 128, 192, 256]
    assert out[2].t_start == ts[128] and out[2].t_end == ts[191]
    assert all(0 < d.latency < 1 and abs(d.proba.sum() - 1) < 1e-9 for d in out)
    assert decoder.latency_summary()["latency"]["n"] == 5


def test_marker_aligned_trials_match_the_offline_causal_run(eegvid):
    pipe, X, y = eegvid
    raw = trials_to_raw(X[:4], y[:4], SFREQ, gap=0.7, lead_in=1.3)
    seen = []
    res = replay(
        pipe,
        raw,
        realtime=False,
        align="markers",
        trial_windows=2,
        chunk_size=9,
        callback=seen.append,
    )
    assert len(res.windows) == 8 and len(res.trials) == 4 and len(seen) == 12
    assert [d.true_label for d in res.trials] == list(y[:4])
    assert [d.position for d in res.windows] == [0, 1] * 4
    onsets = np.round(raw.annotations.onset * SFREQ).astype(int)
    assert [d.start for d in res.windows[::2]] == onsets.tolist()
    online = np.array([d.proba for d in res.windows])
    np.testing.assert_allclose(offline_reference(res.decoder, res.windows), online, atol=TOLERANCE)
    assert res.realtime_factor > 1


# chunk 10: the gap falls between two pushes; 7 and 1000: inside one (as when a
# pull from a loaded machine's stream holds the chunks on both sides of a lost one)
@pytest.mark.parametrize("chunk", [10, 7, 1000])
def test_a_dropped_chunk_is_filled_and_reported(eegvid, chunk):
    decoder = OnlineDecoder(eegvid[0], sfreq=SFREQ)
    x = continuous(4)
    ts = np.arange(x.shape[1]) / SFREQ
    keep = np.r_[0:90, 110 : x.shape[1]]  # 20 samples (0.31 s) lost
    with pytest.warns(OnlineWarning, match="20 samples .* missing"):
        out = _feed_ts(decoder, x[:, keep], ts[keep], chunk)
    assert [d.start for d in out] == [0, 64, 128, 192]  # windows keep their place in time
    assert [d.n_filled for d in out] == [0, 20, 0, 0] and decoder.n_dropped_ == 20


@pytest.mark.parametrize("chunk", [10, 7])
def test_a_long_gap_restarts_the_history(eegvid, chunk):
    decoder = OnlineDecoder(eegvid[0], sfreq=SFREQ, max_fill=0.5)
    x = continuous(4)
    ts = np.arange(x.shape[1]) / SFREQ
    ts[100:] += 3.0
    with pytest.warns(OnlineWarning, match="history restart"):
        out = _feed_ts(decoder, x, ts, chunk)
    # the first window is cut short by the gap; a new segment starts after it
    assert [(d.segment, d.position, d.start) for d in out] == [(0, 0, 0), (1, 0, 100), (1, 1, 164)]


def _feed_ts(decoder, x, ts, chunk=10):
    out = []
    for pos in range(0, x.shape[1], chunk):
        out += decoder.push(x[:, pos : pos + chunk], ts[pos : pos + chunk])
    return out


def test_channel_count_mismatch_says_so(eegvid):
    decoder = OnlineDecoder(eegvid[0], sfreq=SFREQ)
    with pytest.raises(ValueError, match="fitted on 3 channels"):
        decoder.push(np.zeros((2, 10)))


def test_units_off_by_a_million_are_flagged(eegvid):
    decoder = OnlineDecoder(eegvid[0], sfreq=SFREQ)
    with pytest.warns(OnlineWarning, match="unit_scale"):
        _feed(decoder, continuous(4) * 1e6)


def test_a_saved_model_decodes_the_same(eegnet, tmp_path):
    from skeegvid.persistence import save

    path = save(eegnet[0], tmp_path / "model")
    x = continuous(3)
    a = _feed(OnlineDecoder(eegnet[0], sfreq=SFREQ), x)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        b = _feed(OnlineDecoder(str(path), sfreq=SFREQ), x)
    np.testing.assert_allclose([d.proba for d in a], [d.proba for d in b], atol=1e-6)


def test_the_thread_count_is_given_back_on_close(eegnet):
    import torch

    before = torch.get_num_threads()
    wanted = 2 if before == 1 else 1
    with OnlineDecoder(eegnet[0], sfreq=SFREQ, threads=wanted) as decoder:
        assert torch.get_num_threads() == wanted
        decoder.push(continuous(1.5))
    assert torch.get_num_threads() == before
    decoder.close()  # a second close changes nothing
    assert torch.get_num_threads() == before
