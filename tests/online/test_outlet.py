"""Decisions out as an LSL stream, read by an inlet in another process (issue 35)."""

from __future__ import annotations

import json
import subprocess
import sys
import uuid

import numpy as np
import pytest

from .conftest import SFREQ, continuous, lsl_or_skip

READER = r"""
import json, sys, time
from mne_lsl.lsl import StreamInlet, resolve_streams
name, n = sys.argv[1], int(sys.argv[2])
infos = resolve_streams(timeout=30, name=name)
inlet = StreamInlet(infos[0])
inlet.open_stream(timeout=30)
names = inlet.get_sinfo().get_channel_names()
print("ready", flush=True)
got, began = [], time.time()
while len(got) < n and time.time() - began < 60:
    data, ts = inlet.pull_chunk(timeout=0.2)
    got += [[*row.tolist(), float(t)] for row, t in zip(data, ts)]
print(json.dumps({"names": names, "got": got}), flush=True)
"""


def test_every_decision_reaches_a_reader_in_another_process(eegvid):
    lsl_or_skip()
    from skeegvid.online import OnlineDecoder

    pipe, _, y = eegvid
    name = f"skeegvid-decisions-{uuid.uuid4().hex[:8]}"
    decoder = OnlineDecoder(
        pipe, sfreq=SFREQ, outlet=name, align="markers", trial_windows=2, timeout=5.0
    )
    reader = subprocess.Popen(
        [sys.executable, "-c", READER, name, "9"], stdout=subprocess.PIPE, text=True
    )
    try:
        assert reader.stdout.readline().strip() == "ready"
        assert decoder.decision_outlet.wait_for_consumers(30)
        x = continuous(7)
        ts = 500.0 + np.arange(x.shape[1]) / SFREQ
        for onset in (0.5, 3.0, 5.0):
            decoder.add_marker(str(y[0]), 500.0 + onset)
        out = []
        for pos in range(0, x.shape[1], 16):
            out += decoder.push(x[:, pos : pos + 16], ts[pos : pos + 16])
        stdout, _ = reader.communicate(timeout=90)
    finally:
        reader.kill()
        decoder.close()
    assert len(out) == 9  # 3 trials of 2 windows, and their trial decisions
    result = json.loads(stdout.strip().splitlines()[-1])
    classes = [str(c) for c in decoder.classes_]
    assert result["names"] == [f"p_{c}" for c in classes] + ["label", "trial", "segment"]
    got = np.array(result["got"])
    assert len(got) == len(out)
    k = len(classes)
    np.testing.assert_allclose(got[:, :k], [d.proba for d in out])
    assert got[:, k].tolist() == [classes.index(str(d.label)) for d in out]
    assert got[:, k + 1].tolist() == [float(d.kind == "trial") for d in out]
    assert got[:, k + 2].tolist() == [d.segment for d in out]
    # stamped with the source timestamp of the decided window's last sample, in order
    np.testing.assert_allclose(got[:, -1], [d.t_end for d in out], atol=1e-6)
    assert [d.t_end for d in out if d.kind == "window"][0] == pytest.approx(ts[32 + 63])
