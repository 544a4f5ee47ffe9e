"""The causal chain: chunk-size invariance, the fitted parameters, repair and clipping."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import sosfilt

from skeegvid.online import CausalPreprocessor

from .conftest import SFREQ, WINDOW, continuous


def _chain(pipe):
    return CausalPreprocessor.from_pipeline(pipe[:-1], 3, block_size=WINDOW)


def test_chunking_does_not_change_a_single_bit(eegvid):
    pre = _chain(eegvid[0])
    x = continuous(6)
    x[1, 100:103] = np.nan
    x[2, 200] = 1e4  # a spike for the clipper
    whole = pre.transform(x)
    rng = np.random.default_rng(0)
    pre.reset()
    pieces, pos = [], 0
    while pos < x.shape[1]:
        n = int(rng.integers(1, 40))
        pieces.append(pre.process(x[:, pos : pos + n]))
        pos += n
    assert np.array_equal(np.concatenate(pieces, axis=1), whole)
    assert pre.n_repaired_ == 3 and pre.n_clipped_ >= 1


def test_parameters_come_from_the_fitted_pipeline(eegnet_zero_phase):
    # the zero-phase pipeline's steps, each read back as its causal counterpart
    steps = eegnet_zero_phase[0][:-1]
    pre = _chain(eegnet_zero_phase[0])
    pp = steps.steps[0][1]
    assert np.array_equal(pre.sos, pp.named_steps["bandpass"].sos_)
    assert np.array_equal(pre.mean, pp.named_steps["standardize"].mean_)
    assert np.array_equal(pre.scale, pp.named_steps["standardize"].scale_)
    assert pre.clip_z == pp.named_steps["clip"].z and pre.smoothing == 3


def test_band_pass_is_a_causal_sosfilt_with_steady_state_start():
    from scipy.signal import butter, sosfilt_zi

    sos = butter(4, [0.5, 25], "bandpass", fs=SFREQ, output="sos")
    x = continuous(4, n_chans=2)
    out = CausalPreprocessor(2, sos=sos).transform(x)
    zi = sosfilt_zi(sos)[:, None, :] * x[None, :, :1]
    assert np.allclose(out, sosfilt(sos, x, axis=-1, zi=zi)[0])
    # two passes: the offline magnitude response |H|^2, twice the causal filter
    twice = CausalPreprocessor(2, sos=sos, passes=2).transform(x)
    zi2 = sosfilt_zi(sos)[:, None, :] * out[None, :, :1]
    assert np.allclose(twice, sosfilt(sos, out, axis=-1, zi=zi2)[0])


def test_repair_holds_the_last_finite_value():
    pre = CausalPreprocessor(1)
    out = pre.process(np.array([[np.nan, 1.0, np.nan, np.inf, 4.0]]))
    assert out.tolist() == [[0.0, 1.0, 1.0, 1.0, 4.0]]
    assert pre.process(np.array([[np.nan]])).tolist() == [[4.0]]


def test_clipping_uses_the_previous_block_only():
    pre = CausalPreprocessor(1, clip_z=3.0, block_size=10)
    first = np.tile([0.0, 1.0], 5)[None]
    spike = np.full((1, 10), 0.5)
    spike[0, 3] = 100.0
    out1 = pre.process(first)
    out2 = pre.process(spike)
    assert np.array_equal(out1, first)  # nothing to clip in it
    assert out2[0, 3] < 100.0 and pre.n_clipped_ == 1


def test_unknown_step_is_refused():
    from sklearn.preprocessing import StandardScaler

    with pytest.raises(TypeError, match="no causal counterpart"):
        CausalPreprocessor.from_pipeline([("scale", StandardScaler())], 3)
