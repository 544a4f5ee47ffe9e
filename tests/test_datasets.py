"""Tests of skeegvid.datasets: simulator, offline MOABB datasets, file readers."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from sklearn.linear_model import LogisticRegression
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import FunctionTransformer, StandardScaler

from skeegvid.config import data_dir
from skeegvid.datasets import (
    BCIIV2bLocal,
    SimulatedVIG48Dataset,
    load_bciciv2b,
    make_moabb_paradigm,
    muse_epochs,
    read_muse_csv,
    simulate_vig48,
)
from skeegvid.windows import make_windows


def _real_folder(name: str):
    try:
        return data_dir(subfolder=name)
    except FileNotFoundError:
        return None


BCI2B = _real_folder("bciciv2b")
MUSE = _real_folder("muse_eeg_notebooks")
needs_2b = pytest.mark.skipif(BCI2B is None, reason="BCI IV-2b export (../shared/data) absent")
needs_muse = pytest.mark.skipif(MUSE is None, reason="Muse CSV data (../shared/data) absent")


# --------------------------------------------------------------------------- simulator
def test_simulator_deterministic_and_seed_dependent():
    kw = dict(n_days=2, n_trials_per_day=10, grid_shape=(2, 3))
    a, b, c = simulate_vig48(**kw), simulate_vig48(**kw), simulate_vig48(**kw, random_state=1)
    assert len(a.X) == len(b.X) == 20
    for xa, xb in zip(a.X, b.X, strict=True):
        np.testing.assert_array_equal(xa, xb)
    np.testing.assert_array_equal(a.y, b.y)
    assert not np.array_equal(a.y, c.y) or not np.allclose(a.X[0][:, :100], c.X[0][:, :100])


def test_simulator_shapes_labels_days():
    sim = simulate_vig48(n_days=3, n_trials_per_day=96, random_state=0, return_continuous=True)
    assert sim.ch_names == ["AF7", "AF8", "TP9", "TP10"]
    assert sim.sfreq == 256.0 and sim.grid_shape == (6, 8)
    assert len(sim.X) == len(sim.y) == len(sim.day) == 288
    # Balanced: every cell exactly twice per day.
    for d in range(3):
        assert np.array_equal(np.bincount(sim.y[sim.day == d], minlength=48), np.full(48, 2))
    lengths = np.array([x.shape[1] for x in sim.X])
    assert all(x.shape[0] == 4 for x in sim.X)
    assert lengths.min() >= 3 * 256 and lengths.max() <= 6 * 256 and len(set(lengths)) > 10
    # Volts, tens of µV.
    rms = np.sqrt(np.mean(np.concatenate(sim.X, axis=1) ** 2))
    assert 5e-6 < rms < 2e-4
    # The continuous recordings hold the trials at their events.
    assert len(sim.continuous) == 3
    ev = sim.continuous[1]["events"]
    assert list(ev.columns) == ["onset", "duration", "label"] and len(ev) == 96
    first = np.flatnonzero(sim.day == 1)[0]
    o, n = ev.onset[0], ev.duration[0]
    np.testing.assert_array_equal(sim.continuous[1]["data"][:, o : o + n], sim.X[first])
    assert ev.label[0] == sim.y[first]


def test_simulator_fixed_duration_array():
    sim = simulate_vig48(n_days=2, n_trials_per_day=6, grid_shape=(1, 2), fixed_duration=4.0)
    assert isinstance(sim.X, np.ndarray) and sim.X.shape == (12, 4, 1024)
    assert make_windows(sim.X, 256).shape == (12, 4, 4, 256)
    assert sim.day.tolist() == [0] * 6 + [1] * 6


def test_simulator_planted_geometry():
    """AF8 - AF7 grows with the column, AF7 + AF8 falls with the row (row 0 on top)."""
    sim = simulate_vig48(n_days=2, n_trials_per_day=96, fixed_duration=3.0, random_state=3)
    mean = sim.X.mean(-1)
    h, v = mean[:, 1] - mean[:, 0], mean[:, 1] + mean[:, 0]
    col, row = sim.y % 8, sim.y // 8
    for d in range(2):
        m = sim.day == d
        assert np.corrcoef(h[m], col[m])[0, 1] > 0.6
        assert np.corrcoef(v[m], row[m])[0, 1] < -0.4
    flat = simulate_vig48(
        n_days=2, n_trials_per_day=96, fixed_duration=3.0, random_state=3, signal_strength=0
    )
    mean0 = flat.X.mean(-1)
    assert abs(np.corrcoef(mean0[:, 1] - mean0[:, 0], col)[0, 1]) < 0.25


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(grid_shape=(1, 1)), "at least 2 cells"),
        (dict(grid_shape=6), "pair"),
        (dict(cue_duration=(6.0, 3.0)), "cue_duration"),
        (dict(signal_strength=-1), "non-negative"),
        (dict(n_days=0), "positive"),
    ],
)
def test_simulator_rejects_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        simulate_vig48(**kwargs)


def _bin_features(trials, pre):
    """Preprocess, cut 1-s windows, average 16 bins per channel: (n_windows, 64), counts."""
    from skeegvid.validation import to_windows

    win, counts = to_windows([x.astype(np.float32) for x in pre.transform(trials)], 256)
    return win.reshape(len(win), 4, 16, 16).mean(-1).reshape(len(win), -1), counts


def _bin_lr():
    return make_pipeline(StandardScaler(), LogisticRegression(max_iter=300, C=0.1))


def _preprocessed_baseline(seed, signal_strength=1.0, grid_shape=(2, 4), n_trials=144):
    """LR on preprocessed window bins, tested on the last third of day 2.

    Both models train on ``2 * n_trials / 3`` cues: ``within`` on the first two thirds
    of day 2, ``cross`` on the first third of days 0 and 1. Returns (cross, within).
    """
    from skeegvid.preprocessing import make_preprocessing

    sim = simulate_vig48(
        n_days=3,
        n_trials_per_day=n_trials,
        grid_shape=grid_shape,
        signal_strength=signal_strength,
        random_state=seed,
    )
    pre = make_preprocessing(256.0).fit([x for x, d in zip(sim.X, sim.day, strict=True) if d < 2])
    F, counts = _bin_features(sim.X, pre)
    y, day = np.repeat(sim.y, counts), np.repeat(sim.day, counts)
    event = np.repeat(np.arange(len(sim.y)) % n_trials, counts)  # index inside the day
    test = (day == 2) & (event >= 2 * n_trials // 3)
    cross = (day < 2) & (event < n_trials // 3)
    within = (day == 2) & (event < 2 * n_trials // 3)
    return tuple(_bin_lr().fit(F[m], y[m]).score(F[test], y[test]) for m in (cross, within))


def test_simulator_signal_survives_preprocessing_within_beats_cross_day():
    """The planted signal survives the 0.5-45 Hz band-pass and clipping, in every window."""
    chance = 1 / 8
    cross, within = np.mean([_preprocessed_baseline(seed) for seed in range(3)], axis=0)
    assert cross > 4 * chance  # measured 0.64
    assert within > cross + 0.03  # measured 0.72 vs 0.64 at equal training size
    # Control: without the planted signal the same baseline is at chance.
    cross0, within0 = _preprocessed_baseline(0, signal_strength=0.0, n_trials=96)
    assert cross0 < 2 * chance and within0 < 2 * chance


def test_simulator_48_cells_cross_day_grows_with_strength():
    """The study's 6 x 8 task: cross-day window Top-1 of an LR after the preprocessing."""
    from skeegvid.preprocessing import make_preprocessing

    scores = {}
    for strength in (1.0, 3.0):  # strength 0 is at chance: see the 2 x 4 control above
        sim = simulate_vig48(n_days=3, n_trials_per_day=96, signal_strength=strength)
        train = sim.day < 2
        X_tr = [x for x, k in zip(sim.X, train, strict=True) if k]
        X_te = [x for x, k in zip(sim.X, train, strict=True) if not k]
        pre = make_preprocessing(256.0).fit(X_tr)
        (F_tr, c_tr), (F_te, c_te) = _bin_features(X_tr, pre), _bin_features(X_te, pre)
        clf = _bin_lr().fit(F_tr, np.repeat(sim.y[train], c_tr))
        scores[strength] = clf.score(F_te, np.repeat(sim.y[~train], c_te))
    chance = 1 / 48
    assert scores[1.0] > 3 * chance  # measured 0.10
    assert scores[3.0] > scores[1.0] + 0.03  # measured 0.16


# --------------------------------------------------------------------------- MOABB: simulated
def _window_means(X):
    return X[:, :2].mean(-1)


def test_simulated_moabb_dataset_get_data_matches_simulator():
    ds = SimulatedVIG48Dataset(n_subjects=2, n_days=2, n_trials_per_day=12, grid_shape=(2, 3))
    assert list(ds.event_id) == [f"cell_0{i}" for i in range(6)]
    X, y, meta = make_moabb_paradigm(ds).get_data(ds, subjects=[2])
    assert X.shape == (24, 4, 1024)
    assert sorted(meta.session.unique()) == ["0", "1"] and set(meta.run) == {"0"}
    sim = simulate_vig48(
        n_days=2,
        n_trials_per_day=12,
        grid_shape=(2, 3),
        fixed_duration=4.0,
        random_state=ds._subject_seed(2),
    )
    # MOABB scales by unit_factor (1e6): its arrays are in µV.
    np.testing.assert_allclose(X, sim.X * ds.unit_factor, rtol=1e-10, atol=1e-9)
    np.testing.assert_array_equal(y, [f"cell_0{i}" for i in sim.y])


def test_simulated_moabb_dataset_48_cells():
    ds = SimulatedVIG48Dataset(n_subjects=1, n_days=1, n_trials_per_day=48, trial_duration=2.0)
    X, y, _ = make_moabb_paradigm(ds).get_data(ds, subjects=[1])
    assert X.shape == (48, 4, 512) and len(set(y)) == 48 and "cell_47" in y


def test_simulated_moabb_evaluations(tmp_path):
    from moabb.evaluations import CrossSessionEvaluation, WithinSessionEvaluation

    ds = SimulatedVIG48Dataset(n_subjects=1, n_days=2, n_trials_per_day=20, grid_shape=(1, 2))
    paradigm = make_moabb_paradigm(ds)
    pipelines = {
        "means+LR": make_pipeline(
            FunctionTransformer(_window_means), StandardScaler(), LogisticRegression()
        )
    }
    for cls in (WithinSessionEvaluation, CrossSessionEvaluation):
        ev = cls(paradigm=paradigm, datasets=[ds], hdf5_path=tmp_path, overwrite=True)
        res = ev.process(pipelines)
        assert len(res) == 2 and set(res.session) == {"0", "1"}
        assert res.score.mean() > 0.8  # two cells at the grid's left/right edge: easy


# --------------------------------------------------------------------------- BCI IV-2b
def _write_fake_2b(folder, subject=1, sessions=("01T",), n_trials=6, seed=0):
    from scipy.io import savemat

    rng = np.random.default_rng(seed)
    folder.mkdir(parents=True, exist_ok=True)
    out = {}
    for session in sessions:
        data = rng.normal(0, 10, (1000, 3, n_trials))  # µV, time x channel x trial
        label = np.resize([1, 2], n_trials).astype(np.uint8)[:, None]
        savemat(folder / f"B0{subject}{session}.mat", {"data": data, "label": label})
        out[session] = (data, label)
    return out


def test_load_bciciv2b_fake_files(tmp_path):
    written = _write_fake_2b(tmp_path / "bciciv2b", sessions=("01T", "04E"))
    X, y, meta = load_bciciv2b(subjects=1, sessions=["01T", "04E"], path=tmp_path)
    assert X.shape == (12, 3, 1000) and X.dtype == np.float64
    np.testing.assert_allclose(X[:6], written["01T"][0].transpose(2, 1, 0) * 1e-6)
    assert y[:2].tolist() == ["left_hand", "right_hand"]
    assert list(meta.columns) == ["subject", "session", "run", "trial"]
    assert meta.session.tolist() == ["01T"] * 6 + ["04E"] * 6
    assert meta.subject.dtype.kind == "i" and meta.trial.tolist()[:6] == list(range(6))
    # The folder itself works too.
    X2, _, _ = load_bciciv2b(subjects=[1], sessions="04E", path=tmp_path / "bciciv2b")
    np.testing.assert_array_equal(X2, X[6:])


def test_load_bciciv2b_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="nowhere"):
        load_bciciv2b(subjects=[1], path=tmp_path / "nowhere")
    _write_fake_2b(tmp_path / "bciciv2b")
    with pytest.raises(FileNotFoundError, match="B0102T.mat"):
        load_bciciv2b(subjects=[1], sessions=["02T"], path=tmp_path)
    (tmp_path / "bciciv2b" / "B0101T.mat").write_bytes(b"this is not a MATLAB file" * 50)
    with pytest.raises(ValueError, match="Could not read"):
        load_bciciv2b(subjects=[1], sessions=["01T"], path=tmp_path)
    with pytest.raises(ValueError, match="sessions"):
        load_bciciv2b(sessions=["06E"], path=tmp_path)
    with pytest.raises(ValueError, match="subjects"):
        load_bciciv2b(subjects=[10], path=tmp_path)


def test_bciciv2b_local_moabb_on_fake_files(tmp_path):
    from moabb.paradigms import LeftRightImagery

    sessions = ("01T", "02T", "03T", "04E", "05E")
    written = _write_fake_2b(tmp_path / "bciciv2b", sessions=sessions)
    ds = BCIIV2bLocal(path=tmp_path)
    X, y, meta = make_moabb_paradigm(ds).get_data(ds, subjects=[1])
    Xl, yl, ml = load_bciciv2b(subjects=[1], path=tmp_path)
    assert X.shape == (30, 3, 1000)
    np.testing.assert_allclose(X, Xl * ds.unit_factor, atol=1e-9)
    np.testing.assert_array_equal(y, yl)
    assert meta.session.tolist() == ml.session.tolist()
    assert sorted(meta.session.unique()) == list(sessions)
    assert written["05E"][0].shape == (1000, 3, 6)
    X8, _, _ = LeftRightImagery().get_data(ds, subjects=[1])
    assert X8.shape == (30, 3, 1000)


@needs_2b
def test_bciciv2b_one_real_file():
    X, y, meta = load_bciciv2b(subjects=[1], sessions=["01T"])
    assert X.shape == (120, 3, 1000)
    assert (y == "left_hand").sum() == 60 and (y == "right_hand").sum() == 60
    # Volts: band-passed EEG of a few µV to tens of µV.
    assert 1e-7 < X.std() < 1e-4
    assert meta.session.unique().tolist() == ["01T"]


@pytest.mark.realdata
@needs_2b
def test_bciciv2b_real_counts():
    assert len(list(BCI2B.glob("B0*.mat"))) == 45
    X, y, meta = load_bciciv2b()
    assert X.shape == (45 * 120, 3, 1000)
    counts = meta.assign(y=y).groupby(["subject", "session", "y"]).size()
    assert len(counts) == 90 and (counts == 60).all()
    assert np.isfinite(X).all()


@pytest.mark.realdata
@needs_2b
def test_bciciv2b_local_real_moabb(tmp_path):
    from moabb.evaluations import CrossSessionEvaluation
    from moabb.paradigms import LeftRightImagery
    from pyriemann.estimation import Covariances
    from pyriemann.tangentspace import TangentSpace

    ds = BCIIV2bLocal()
    ds.subject_list = [4]  # the best 2b subject
    X, y, meta = LeftRightImagery().get_data(ds, subjects=[4])
    assert X.shape == (600, 3, 1000)
    assert sorted(meta.session.unique()) == ["01T", "02T", "03T", "04E", "05E"]
    pipe = {"TS+LR": make_pipeline(Covariances("oas"), TangentSpace(), LogisticRegression())}
    res = CrossSessionEvaluation(
        paradigm=LeftRightImagery(), datasets=[ds], hdf5_path=tmp_path, overwrite=True
    ).process(pipe)
    assert res.score.mean() > 0.8  # ROC-AUC


# --------------------------------------------------------------------------- Muse
def _write_muse_csv(path, marker_col="Marker0", n=1024):
    rng = np.random.default_rng(0)
    df = pd.DataFrame(
        {
            "timestamps": 1.5e9 + np.arange(n) / 256.0,
            "TP9": rng.normal(0, 10, n),
            "AF7": rng.normal(0, 10, n),
            "AF8": rng.normal(0, 10, n),
            "TP10": rng.normal(0, 10, n),
            "Right AUX": rng.normal(0, 100, n),
            marker_col: 0,
        }
    )
    df.loc[[100, 400, 700], marker_col] = [1, 2, 1]
    df.to_csv(path, index=False)
    return df


@pytest.mark.parametrize("marker_col", ["Marker", "Marker0"])
def test_read_muse_csv(tmp_path, marker_col):
    df = _write_muse_csv(tmp_path / "rec.csv", marker_col)
    raw = read_muse_csv(tmp_path / "rec.csv")
    assert raw.ch_names == ["TP9", "AF7", "AF8", "TP10"] and raw.info["sfreq"] == 256.0
    np.testing.assert_allclose(raw.get_data()[1], df["AF7"].to_numpy() * 1e-6)
    np.testing.assert_allclose(raw.annotations.onset, np.array([100, 400, 700]) / 256.0)
    assert list(raw.annotations.description) == ["1", "2", "1"]

    raw2 = read_muse_csv(
        tmp_path / "rec.csv",
        mapping={1: "left", 2: "right"},
        channels=["AF7", "AF8", "TP9", "TP10"],
    )
    assert raw2.ch_names == ["AF7", "AF8", "TP9", "TP10"]
    assert list(raw2.annotations.description) == ["left", "right", "left"]
    epochs = muse_epochs(raw2)
    X = epochs.get_data()
    assert X.shape == (3, 4, 256)
    np.testing.assert_allclose(X[1, 0], df["AF7"].to_numpy()[400:656] * 1e-6)
    assert sorted(epochs.event_id) == ["left", "right"]


def test_read_muse_csv_errors(tmp_path):
    with pytest.raises(FileNotFoundError):
        read_muse_csv(tmp_path / "missing.csv")
    df = _write_muse_csv(tmp_path / "rec.csv").drop(columns="TP10")
    df.to_csv(tmp_path / "bad.csv", index=False)
    with pytest.raises(ValueError, match="TP10"):
        read_muse_csv(tmp_path / "bad.csv")


@needs_muse
def test_read_muse_csv_real_file():
    path = MUSE / "visual/left-right/subject1/session1/data_2017-01-27-16.11.50.csv"
    if not path.is_file():
        pytest.skip(f"{path} absent")
    raw = read_muse_csv(path, mapping={1: "left", 2: "right"})
    assert raw.n_times == 30732
    desc = list(raw.annotations.description)
    assert desc.count("left") == 143 and desc.count("right") == 117
    assert 1e-6 < np.median(np.abs(raw.get_data())) < 1e-3  # V, not µV
