"""Tests of :mod:`skeegvid.preprocessing.cleaning`: non-finite repair and clipping (SPEC §3)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from skeegvid.preprocessing import NonFiniteRepair, NonFiniteWarning, RobustClipper


def test_nonfinite_repair_counts_and_interpolates(rng):
    X = rng.standard_normal((3, 4, 50))
    planted = [(0, 0, 10), (0, 0, 11), (1, 2, 0), (1, 2, 49), (2, 3, 25)]
    values = [np.nan, np.inf, -np.inf, np.nan, np.nan]
    Xn = X.copy()
    for (i, c, t), v in zip(planted, values, strict=True):
        Xn[i, c, t] = v
    k = len(planted)
    rep = NonFiniteRepair().fit(Xn)
    assert rep.n_repaired_ == k
    with pytest.warns(NonFiniteWarning, match=f"repaired {k} non-finite"):
        Y = rep.transform(Xn)
    assert rep.last_n_repaired_ == k
    assert np.all(np.isfinite(Y))
    assert np.isnan(Xn[0, 0, 10])  # input untouched
    # Linear interpolation between neighbours 9 and 12.
    np.testing.assert_allclose(
        Y[0, 0, 10:12], np.interp([10, 11], [9, 12], [X[0, 0, 9], X[0, 0, 12]])
    )
    np.testing.assert_allclose(Y[2, 3, 25], (X[2, 3, 24] + X[2, 3, 26]) / 2)
    # Constant extrapolation at the edges.
    assert Y[1, 2, 0] == X[1, 2, 1] and Y[1, 2, 49] == X[1, 2, 48]
    # Everything else unchanged.
    mask = np.ones(X.shape, bool)
    for i, c, t in planted:
        mask[i, c, t] = False
    np.testing.assert_array_equal(Y[mask], X[mask])


def test_nonfinite_repair_all_nan_channel_and_clean_input(rng):
    X = rng.standard_normal((2, 2, 20))
    X[1, 0] = np.nan
    with pytest.warns(NonFiniteWarning, match="repaired 20 "):
        Y = NonFiniteRepair().fit_transform(X)
    np.testing.assert_array_equal(Y[1, 0], 0.0)
    clean = rng.standard_normal((2, 2, 20))
    rep = NonFiniteRepair().fit(clean)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        np.testing.assert_array_equal(rep.transform(clean), clean)
    assert rep.n_repaired_ == 0 and rep.last_n_repaired_ == 0


def test_clipper_bounds_planted_spike(rng):
    X = rng.standard_normal((2, 3, 400))
    X[1, 2, 123] = 1000.0
    Y = RobustClipper(z=5.0).fit_transform(X)
    x = X[1, 2]
    med = np.median(x)
    bound = med + 5.0 * 1.4826 * np.median(np.abs(x - med))
    assert Y[1, 2, 123] == pytest.approx(bound)
    assert Y[1, 2, 123] < 10.0
    # Gaussian samples sit inside 5 robust sigmas: nothing else moves.
    keep = np.ones(X.shape, bool)
    keep[1, 2, 123] = False
    np.testing.assert_array_equal(Y[keep], X[keep])


def test_clipper_is_per_trial():
    # The same trial is clipped the same whatever other trials come with it.
    rng = np.random.default_rng(1)
    a = rng.standard_normal((1, 2, 200))
    a[0, 0, 7] = 50.0
    b = 100.0 * rng.standard_normal((3, 2, 200))
    clip = RobustClipper().fit(a)
    np.testing.assert_array_equal(clip.transform(a)[0], clip.transform(np.concatenate([a, b]))[0])
