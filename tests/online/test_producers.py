"""Real producers (issue 35): a plain StreamOutlet in another process, irregular chunks, faults.

Each fault ends with a clear message or a health flag: no crash, and no
decision made on corrupt data. Localhost only; every run is bounded (the
producer lives at most about a minute, the decoder stops on a timeout).
"""

from __future__ import annotations

import json
import subprocess
import sys
import uuid
import warnings
from pathlib import Path

import numpy as np
import pytest

from .conftest import SFREQ, WINDOW, lsl_or_skip

PRODUCER = Path(__file__).with_name("_producer.py")


@pytest.fixture(autouse=True)
def _lsl():
    lsl_or_skip()


class Producer:
    """The producer process; ``plan`` is what it will send."""

    def __init__(self, **cfg):
        self.name = cfg.setdefault("name", f"skeegvid-producer-{uuid.uuid4().hex[:8]}")
        cfg.setdefault("source_id", uuid.uuid4().hex)
        cfg.setdefault("type", "EEG")
        cfg.setdefault("sfreq", SFREQ)
        cfg.setdefault("ch_names", ["ch0", "ch1", "ch2"])
        cfg.setdefault("seed", 0)
        self.cfg = cfg
        self.proc = subprocess.Popen(
            [sys.executable, str(PRODUCER), json.dumps(cfg)],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )
        line = self.proc.stdout.readline()
        assert line.startswith("plan "), line
        self.plan = json.loads(line[5:])

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        try:
            self.proc.stdin.close()
            self.proc.wait(timeout=10)
            self.proc.stdout.close()
        except Exception:
            self.proc.kill()
            self.proc.wait()


def _run(decoder, **kwargs):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = decoder.run(**kwargs)
    decoder.close()
    return out, " | ".join(str(w.message) for w in caught)


def test_irregular_chunks_a_lost_chunk_nan_samples_and_a_stall(eegvid):
    from skeegvid.online import OnlineDecoder

    faults = {"drop_after": 100, "nan": [5 * WINDOW, 6 * WINDOW], "stall": [7 * WINDOW, 2.0]}
    with Producer(seconds=9.0, faults=faults) as producer:
        decoder = OnlineDecoder(
            eegvid[0], producer.name, marker_stream=None, timeout=8.0, stall_warning=0.5
        )
        out, messages = _run(decoder, max_samples=producer.plan["n_pushed"])
    lost = producer.plan["n_dropped"]
    assert decoder.stop_reason.startswith("all "), (decoder.stop_reason, messages)
    # every window in its place, despite the jitter and the lost chunk
    assert [d.start for d in out] == [i * WINDOW for i in range(9)], messages
    assert f"{lost} samples" in messages and "dropped a chunk" in messages
    assert decoder.n_dropped_ == lost and out[1].n_filled + out[2].n_filled == lost
    # the NaN second: flagged, no label; the rest decided
    assert out[5].flags == ("repaired",) and out[5].label is None and "flagged" in messages
    assert all(d.valid and np.isfinite(d.proba).all() for i, d in enumerate(out) if i != 5)
    assert "(delayed?)" in messages and "resumed after" in messages
    assert "declares" not in messages  # the timestamps keep the nominal rate


def test_constant_timestamps_lose_no_sample(eegvid):
    from skeegvid.online import OnlineDecoder

    with Producer(seconds=6.0, constant_ts=True) as producer:
        decoder = OnlineDecoder(eegvid[0], producer.name, marker_stream=None, timeout=8.0)
        out, messages = _run(decoder, max_samples=producer.plan["n_pushed"])
    assert decoder.stop_reason.startswith("all "), (decoder.stop_reason, messages)
    assert [d.start for d in out] == [i * WINDOW for i in range(6)]
    assert "timestamps do not advance" in messages  # and the user is told


def test_an_outlet_restarted_is_reconnected(eegvid):
    from skeegvid.online import OnlineDecoder

    with Producer(seconds=7.0, faults={"restart": [3 * WINDOW, 1.5]}) as producer:
        decoder = OnlineDecoder(
            eegvid[0], producer.name, marker_stream=None, timeout=8.0, stall_warning=0.5
        )
        # it ends when the producer is done (8 s without samples): samples in
        # flight at a reconnection may be lost, so their count is not waited for
        out, messages = _run(decoder)
    assert "the stream stopped" in decoder.stop_reason, (decoder.stop_reason, messages)
    assert "history restart" in messages  # the 1.5-s hole is more than max_fill
    before = [d for d in out if d.segment == 0]
    after = [d for d in out if d.segment == 1]
    assert [d.start for d in before] == [0, 64, 128] and len(after) >= 2, messages
    assert all(d.valid for d in out)


def test_a_muse_stream_from_a_recording():
    from mne_lsl.stream import StreamLSL

    from skeegvid import EEGVIDClassifier, make_pipeline, make_preprocessing
    from skeegvid.config import data_dir
    from skeegvid.online import ChannelMismatchError, OnlineDecoder

    try:
        folder = Path(data_dir(subfolder="muse_eeg_notebooks"))
    except FileNotFoundError:
        pytest.skip("Muse CSV data (../shared/data) absent")
    csv = sorted(folder.glob("visual/left-right/subject1/session1/*.csv"))[0]
    rec = np.loadtxt(csv, delimiter=",", skiprows=1, usecols=range(1, 5), max_rows=256 * 40)
    X = np.stack([rec[i * 256 : (i + 1) * 256].T for i in range(40)])
    y = np.arange(40) % 2
    clf = EEGVIDClassifier("EEGNetv4", sfreq=256.0, max_epochs=1, verbose=0, random_state=0)
    pipe = make_pipeline(make_preprocessing(256.0), clf)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        pipe.fit(X, y)
    muse = ["TP9", "AF7", "AF8", "TP10", "Right AUX"]
    source_id = uuid.uuid4().hex  # "Muse" is a common name: connect by source id too
    cfg = dict(name="Muse", source_id=source_id, sfreq=256.0, ch_names=muse, csv=str(csv))
    with Producer(seconds=6.0, ts_jitter=0.002, **cfg) as producer:
        stream = StreamLSL(10, name="Muse", stype="EEG", source_id=source_id)
        stream.connect(timeout=10)  # with its acquisition thread, as a user would
        try:
            # the 4 EEG channels of the model are not the Muse's 5: a clear message
            with pytest.raises(ChannelMismatchError, match="has 5 channels .*Right AUX.* on 4"):
                OnlineDecoder(pipe, stream, marker_stream=None)
            decoder = OnlineDecoder(pipe, stream, marker_stream=None, picks=muse[:4], timeout=8.0)
            out, messages = _run(decoder, max_samples=producer.plan["n_pushed"])
        finally:
            stream.disconnect()
    assert decoder.stop_reason.startswith("all "), (decoder.stop_reason, messages)
    assert [d.start for d in out] == [i * 256 for i in range(6)], messages
    assert all(d.valid and d.t_end > d.t_start for d in out)
    assert decoder.n_dropped_ == 0 and "declares" not in messages
