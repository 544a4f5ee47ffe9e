"""A test EEG producer in its own process: a plain LSL StreamOutlet, as muselsl or OpenBCI push.

``python _producer.py JSON``, where JSON holds ``name``, ``source_id``,
``sfreq``, ``ch_names``, ``type``, ``seconds``, ``seed``, optionally ``csv``
(a Muse recording to stream, its columns TP9..Right AUX, in µV) and
``faults``: ``drop_after`` (the first chunk starting at or after this sample
is never sent), ``nan`` ([start, stop] samples are NaN), ``stall`` ([sample,
seconds]: nothing is sent for that long, then the late chunks come),
``restart`` ([sample, seconds]: the outlet is destroyed, and recreated with the
same source id after that long; the samples of the down time never come).

Chunks of 1-32 samples, sent at their time plus a jitter of up to 10 ms,
stamped on the LSL clock at the nominal rate (plus ``ts_jitter`` s of noise;
all alike with ``constant_ts``).
Prints ``plan {"n_pushed": ...}`` first, then waits for a consumer, streams,
prints ``done`` and keeps the outlet open until stdin closes (at most 60 s).
"""

from __future__ import annotations

import json
import sys
import threading
import time
import warnings

import numpy as np
from mne_lsl.lsl import StreamInfo, StreamOutlet, local_clock


def _outlet(cfg):
    info = StreamInfo(
        cfg["name"], cfg["type"], len(cfg["ch_names"]), cfg["sfreq"], "float32", cfg["source_id"]
    )
    info.set_channel_names(cfg["ch_names"])
    return StreamOutlet(info, chunk_size=1)


def main(cfg) -> None:
    warnings.filterwarnings("ignore", message="A single sample is pushed")
    rng = np.random.default_rng(cfg["seed"])
    sfreq, n_chans = float(cfg["sfreq"]), len(cfg["ch_names"])
    n = int(cfg["seconds"] * sfreq)
    if cfg.get("csv"):
        data = np.loadtxt(cfg["csv"], delimiter=",", skiprows=1, usecols=range(1, 6), max_rows=n)
    else:
        t = np.arange(n) / sfreq
        data = 10 * rng.standard_normal((n, n_chans)) + 15 * np.sin(2 * np.pi * 7 * t)[:, None]
    faults = cfg.get("faults", {})
    if "nan" in faults:
        data[faults["nan"][0] : faults["nan"][1]] = np.nan
    sizes, pos = [], 0
    while pos < n:
        sizes.append(min(int(rng.integers(1, 33)), n - pos))
        pos += sizes[-1]
    starts = np.r_[0, np.cumsum(sizes)[:-1]]
    drop = -1
    if "drop_after" in faults:
        drop = int(np.flatnonzero(starts >= faults["drop_after"])[0])
    restart = faults.get("restart", [n + 1, 0])
    skip = int(restart[1] * sfreq)
    sent = [
        (a, s)
        for i, (a, s) in enumerate(zip(starts, sizes))
        if i != drop and not restart[0] <= a < restart[0] + skip
    ]
    n_dropped = sizes[drop] if drop >= 0 else 0
    print("plan " + json.dumps({"n_pushed": int(sum(s for _, s in sent)), "n_dropped": n_dropped}))
    sys.stdout.flush()
    outlet = _outlet(cfg)
    outlet.wait_for_consumers(60)
    t0 = local_clock() + 0.1
    stalled = restarted = False
    for a, s in sent:
        a = int(a)
        if "stall" in faults and not stalled and a >= faults["stall"][0]:
            stalled = True
            time.sleep(faults["stall"][1])
        if not restarted and a >= restart[0]:
            restarted = True
            # let the consumer receive what was sent before the outlet goes: the
            # fault is the down time's samples, not a race with the send queue
            linger = min(0.5, restart[1])
            time.sleep(linger)
            del outlet
            time.sleep(restart[1] - linger)
            outlet = _outlet(cfg)
            outlet.wait_for_consumers(60)  # the decoder's inlet recovers by source id
        stamps = t0 + np.arange(a, a + s) / sfreq
        wait = stamps[-1] + rng.uniform(0, 0.01) - local_clock()
        stamps += rng.normal(0, cfg.get("ts_jitter", 0.0), s)
        if cfg.get("constant_ts"):  # a device that stamps every sample alike
            stamps[:] = t0
        if wait > 0:
            time.sleep(wait)
        outlet.push_chunk(np.ascontiguousarray(data[a : a + s], dtype=np.float32), stamps)
    print("done", flush=True)
    closed = threading.Event()
    threading.Thread(target=lambda: (sys.stdin.read(), closed.set()), daemon=True).start()
    closed.wait(60)


if __name__ == "__main__":
    main(json.loads(sys.argv[1]))
