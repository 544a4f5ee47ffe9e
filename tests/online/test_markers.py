"""MarkerTrack: pending markers wait for their samples; labels hold for their trial only."""

import numpy as np

from skeegvid.online.buffer import SampleRing
from skeegvid.online.markers import MarkerTrack

SFREQ = 100.0


def _ring(n_samples):
    ring = SampleRing(1, 1000)
    ts = np.arange(n_samples) / SFREQ
    ring.append(np.zeros((1, n_samples)), ts, np.zeros(n_samples, dtype=bool))
    return ring


def test_a_marker_ahead_of_its_samples_waits():
    track = MarkerTrack({"left": 0}, SFREQ)
    track.add("left", 2.0)  # sample 200; only 100 samples have arrived
    assert track.resolve(_ring(100)) == []
    assert track.pending == [("left", 2.0)]
    assert track.resolve(_ring(300)) == [("left", 2.0, 200, 0)]
    assert track.pending == [] and track.resolved == [(200, 0)]


def test_label_holds_from_tmin_for_the_trial_length_only():
    track = MarkerTrack({"left": 0, "right": 1}, SFREQ, tmin=0.5, trial_samples=100)
    track.add("left", 1.0)  # onset 100: trial 150..250
    track.add("beep", 3.0)  # a marker that names no class
    track.resolve(_ring(400))
    assert track.label_at(149) is None
    assert track.label_at(150) == 0 and track.label_at(249) == 0
    assert track.label_at(250) is None
    assert track.label_at(360) is None  # the latest marker has no label


def test_without_a_trial_length_a_label_lasts_until_the_next_marker():
    track = MarkerTrack({"left": 0, "right": 1}, SFREQ)
    track.add("left", 0.5)
    track.add("right", 2.0)
    track.resolve(_ring(400))
    assert track.label_at(10) is None
    assert track.label_at(199) == 0
    assert track.label_at(399) == 1
