"""On a localhost LSL stream: replay through PlayerLSL, dropped/delayed chunks, a stop, channels."""

from __future__ import annotations

import threading
import time
import uuid
import warnings

import numpy as np
import pytest

from .conftest import SFREQ, continuous, lsl_or_skip

TOLERANCE = 1e-5


@pytest.fixture(autouse=True)
def _lsl():
    lsl_or_skip()


def _outlet(n_chans: int = 3):
    from mne_lsl.lsl import StreamInfo, StreamOutlet

    name = f"skeegvid-test-{uuid.uuid4().hex[:8]}"
    info = StreamInfo(name, "eeg", n_chans, SFREQ, "float64", uuid.uuid4().hex[:8])
    info.set_channel_names([f"ch{i}" for i in range(n_chans)])
    return name, StreamOutlet(info, chunk_size=8)


def test_replay_through_player_lsl_decides_every_window(eegvid):
    from skeegvid.online import offline_reference, replay, trials_to_raw

    pipe, X, y = eegvid
    # A long lead-in: the decoder must be connected before the first marker, and
    # preparing the model (tracing, checks) takes seconds on a loaded machine.
    raw = trials_to_raw(X[:2], y[:2], SFREQ, gap=0.5, lead_in=8.0)
    # a generous timeout: on a loaded machine the player thread can stall for seconds
    res = replay(pipe, raw, chunk_size=8, align="markers", trial_windows=2, timeout=10.0)
    got = [(d.segment, d.position) for d in res.windows]
    assert got == [(0, 0), (0, 1), (1, 0), (1, 1)], (res.stop_reason, res.n_dropped, res.duration_s)
    assert [d.true_label for d in res.trials] == list(y[:2])
    assert all(d.lag is not None and d.t_end > d.t_start for d in res.windows)
    online = np.array([d.proba for d in res.windows])
    np.testing.assert_allclose(offline_reference(res.decoder, res.windows), online, atol=TOLERANCE)
    assert res.n_dropped == 0 and res.latency["n"] == 4


def test_dropped_and_delayed_chunks_and_a_stopped_stream(eegvid):
    from skeegvid.online import OnlineDecoder

    name, outlet = _outlet()
    x = continuous(4.0).T  # (n_samples, n_chans)

    # The delay is far above stall_warning, so that a decoder loop starved of CPU
    # still sees the stall (a 0.8-s delay went unseen while two benchmark
    # processes held both cores); the timeout is far above the delay, so that a
    # pushing thread oversleeping is not taken for a stopped stream.
    decoder = OnlineDecoder(eegvid[0], name, marker_stream=None, timeout=5.0, stall_warning=0.3)
    ts0 = __import__("mne_lsl").lsl.local_clock()

    def push():
        for i, pos in enumerate(range(0, len(x), 8)):
            if i == 10:
                continue  # a dropped chunk: its 8 samples never arrive
            if i == 20:
                time.sleep(2.0)  # a delayed chunk: nothing for 2 s, then it comes
            stamps = ts0 + np.arange(pos, min(pos + 8, len(x))) / SFREQ
            outlet.push_chunk(np.ascontiguousarray(x[pos : pos + 8]), stamps)
            time.sleep(0.01)
        # then the stream stops: the outlet stays, no samples come

    thread = threading.Thread(target=push, daemon=True)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        thread.start()
        out = decoder.run()
    decoder.close()
    thread.join()
    messages = " | ".join(str(w.message) for w in caught)
    assert "8 samples" in messages and "dropped a chunk" in messages
    assert "(delayed?)" in messages and "resumed after" in messages
    assert "the stream stopped" in decoder.stop_reason
    assert [d.start for d in out] == [0, 64, 128, 192]  # every window, in its place
    assert sum(d.n_filled for d in out) == 8


def test_a_channel_count_mismatch_is_a_clear_error(eegvid):
    from skeegvid.online import ChannelMismatchError, OnlineDecoder

    name, outlet = _outlet(n_chans=2)
    with pytest.raises(ChannelMismatchError, match="has 2 channels .* fitted on 3"):
        OnlineDecoder(eegvid[0], name, marker_stream=None)
    del outlet


def test_cli_replay_and_a_missing_stream(eegnet, tmp_path, capsys):
    from skeegvid.cli import main
    from skeegvid.persistence import save

    pipe, X, y = eegnet
    model = save(pipe, tmp_path / "model")
    np.savez(tmp_path / "rec.npz", X=X[:1], y=y[:1], sfreq=SFREQ)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        code = main(
            [
                "online",
                "--model",
                str(model),
                "--replay",
                str(tmp_path / "rec.npz"),
                "--trial-windows",
                "2",
                "--chunk-size",
                "8",
                "--json",
                str(tmp_path / "s.json"),
            ]
        )
    out = capsys.readouterr().out
    assert code == 0, out
    lines = out.splitlines()
    assert sum(line.startswith("window  ") for line in lines) == 2, out
    assert any(line.startswith("trial  ") for line in lines) and "latency (window" in out
    assert (tmp_path / "s.json").stat().st_size > 0
    code = main(["online", "--model", str(model), "--stream", "no-such-stream", "--timeout", "0.5"])
    assert code == 2 and "Could not connect" in capsys.readouterr().err
