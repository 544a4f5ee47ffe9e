"""Bad input: each category gets a clear, specific error, or a documented repair.

The categories are listed in docs/reliability.md ("Bad input"); every
``pytest.param`` id below is one of them.
"""

import warnings

import numpy as np
import pytest
import torch
from _data import planted_trials
from hypothesis import given, settings
from hypothesis import strategies as st
from sklearn.exceptions import NotFittedError
from sklearn.linear_model import LogisticRegression

from skeegvid import CandidateSelector, EEGVIDClassifier, TLPPretrainer, make_preprocessing
from skeegvid.config import data_dir
from skeegvid.datasets.bciciv2b import load_bciciv2b
from skeegvid.nn.data import EventCollator, EventDataset
from skeegvid.preprocessing import NonFiniteWarning
from skeegvid.selection import masks_to_cells
from skeegvid.windows import cut_events, make_contexts

WIN = 64
FAST = dict(window_size=WIN, latent_dim=16, batch_size=32, verbose=0, max_epochs=1, random_state=0)
CH_NAMES = ["C3", "Cz", "C4"]


def _clf(**kw):
    return EEGVIDClassifier("EEGNetv4", pretrain=False, **{**FAST, **kw})


def _epochs(X, sfreq=64.0, ch_names=CH_NAMES):
    import mne

    info = mne.create_info(list(ch_names), sfreq, ch_types="eeg")
    return mne.EpochsArray(X.astype(np.float64), info, verbose="error")


@pytest.fixture(scope="module")
def data():
    return planted_trials(n_trials=12, n_windows=2, window=WIN, seed=0)


@pytest.fixture(scope="module")
def fitted(data):
    """A classifier fitted on mne.Epochs: it knows sfreq and the channel names."""
    X, y = data
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return _clf().fit(_epochs(X), y)


def _with(X, index, value):
    X = X.copy()
    X[index] = value
    return X


# ----------------------------------------------------------------------------- fit
FIT_CASES = [
    pytest.param(
        lambda X, y: (_with(X, (0, 0, 5), np.nan), y),
        ValueError,
        r"X contains 1 NaN or infinite value\(s\).*make_preprocessing",
        id="nan",
    ),
    pytest.param(
        lambda X, y: (_with(X, (1, 2, 3), np.inf), y), ValueError, "1 NaN or infinite", id="inf"
    ),
    pytest.param(lambda X, y: (X[..., None], y), ValueError, r"4 dimension\(s\)", id="wrong-ndim"),
    pytest.param(
        lambda X, y: (X[0], y[:3]), ValueError, r"2-D array looks like one trial", id="2d-input"
    ),
    pytest.param(lambda X, y: (X[:0], y[:0]), ValueError, "X is empty", id="empty-X"),
    pytest.param(lambda X, y: ([], []), ValueError, "X is empty", id="empty-list"),
    pytest.param(lambda X, y: (X[:1], y[:1]), ValueError, r"y has 1 class\(es\)", id="one-trial"),
    pytest.param(
        lambda X, y: (X, y[:-1]), ValueError, "X has 12 trials but y has 11 labels", id="X-y-length"
    ),
    pytest.param(
        lambda X, y: (X, np.zeros_like(y)), ValueError, "needs at least 2", id="single-class"
    ),
    pytest.param(
        lambda X, y: (X, _with(y.astype(float), 0, np.nan)),
        ValueError,
        "NaN or infinite labels",
        id="nan-label",
    ),
    pytest.param(lambda X, y: (X, np.c_[y, y]), ValueError, "y must be 1-D", id="2d-y"),
    pytest.param(lambda X, y: (X.astype(str), y), TypeError, "must be numeric", id="non-numeric"),
    pytest.param(
        lambda X, y: (X.astype(object), y), TypeError, "must be numeric", id="object-dtype"
    ),
    pytest.param(lambda X, y: (X + 1j, y), TypeError, "real-valued", id="complex"),
    pytest.param(
        lambda X, y: (X[:, :, : WIN // 2], y),
        ValueError,
        "shorter than one window of 64 samples",
        id="window-longer-than-trial",
    ),
    pytest.param(lambda X, y: (X[:, :0], y), ValueError, "0 channels", id="no-channels"),
    pytest.param(
        lambda X, y: ([X[0], X[1, :2]], y[:2]),
        ValueError,
        "differ in their number of channels",
        id="ragged-channels",
    ),
    pytest.param(
        lambda X, y: ([X[0], X[1][0]], y[:2]), ValueError, "must be 2-D", id="ragged-ndim"
    ),
]


@pytest.mark.parametrize(("make", "error", "match"), FIT_CASES)
def test_fit_rejects_bad_input(data, make, error, match):
    X, y = make(*data)
    with pytest.raises(error, match=match):
        _clf().fit(X, y)


PARAM_CASES = [
    pytest.param(lambda: _clf(window_size=0), "window_size must be a positive", id="window-size"),
    pytest.param(lambda: _clf(decision="mean"), "decision must be one of", id="decision"),
    pytest.param(lambda: _clf(val_ratio=1.5), r"val_ratio must be in \[0, 1\)", id="val-ratio"),
    pytest.param(
        lambda: TLPPretrainer("EEGNetv4", n_history=0, **FAST), "n_history must be", id="n-history"
    ),
    pytest.param(
        lambda: TLPPretrainer("EEGNetv4", ema_decay=2.0, **FAST), "ema_decay", id="ema-decay"
    ),
    pytest.param(
        lambda: EEGVIDClassifier("NoSuchNet", pretrain=False, **FAST),
        "NoSuchNet",
        id="unknown-backbone",
    ),
    pytest.param(
        lambda: EEGVIDClassifier("EEGNetv4", pretrain="yes", **FAST),
        "pretrain must be True, False",
        id="pretrain-type",
    ),
    pytest.param(
        lambda: _clf(sfreq=128.0),
        "Epochs have sfreq=64.0 Hz but the estimator was given sfreq=128.0",
        id="epochs-sfreq-vs-param",
    ),
]


@pytest.mark.parametrize(("make", "match"), PARAM_CASES)
def test_bad_parameters(data, make, match):
    X, y = data
    with pytest.raises((ValueError, TypeError), match=match):
        make().fit(_epochs(X), y)


# ------------------------------------------------------------------------- predict
PREDICT_CASES = [
    pytest.param(
        lambda X: X[:, :2],
        "X has 2 channels, but the estimator was fitted on 3",
        id="channel-count",
    ),
    pytest.param(lambda X: X[:, :, :40], "shorter than one window of 64", id="short-trials"),
    pytest.param(lambda X: _with(X, (0, 1, 1), -np.inf), "NaN or infinite", id="inf-predict"),
    pytest.param(lambda X: X[0], "looks like one trial", id="2d-predict"),
    pytest.param(
        lambda X: _epochs(X, sfreq=128.0),
        "Epochs have sfreq=128.0 Hz, but the estimator was fitted at 64.0 Hz",
        id="epochs-sfreq",
    ),
    pytest.param(
        lambda X: _epochs(X, ch_names=["C3", "C4", "Pz"]),
        r"Epochs have channels \['C3', 'C4', 'Pz'\], but the estimator was fitted on",
        id="epochs-channel-set",
    ),
]


@pytest.mark.parametrize(("make", "match"), PREDICT_CASES)
def test_predict_rejects_bad_input(fitted, data, make, match):
    X, _ = data
    with pytest.raises(ValueError, match=match):
        fitted.predict(make(X))


def test_score_with_unseen_or_missing_labels(fitted, data):
    X, y = data
    with pytest.raises(ValueError, match=r"not seen in fit: \[7\]"):
        fitted.top_k_score(X, np.where(y == 0, 7, y), k=1, level="trial")
    with pytest.raises(ValueError, match="X has 12 trials but y has 11"):
        fitted.score(X, y[:-1])
    with pytest.raises(ValueError, match="level must be"):
        fitted.top_k_score(X, y, level="event")


def test_not_fitted():
    X, _ = planted_trials(n_trials=4, n_windows=2)
    with pytest.raises(NotFittedError):
        _clf().predict(X)
    with pytest.raises(NotFittedError):
        TLPPretrainer().transform(X)


@pytest.mark.parametrize("dtype", [np.float16, np.int16, np.int64, np.float64, bool])
def test_other_real_dtypes_are_cast(fitted, data, dtype):
    """Documented repair: float16, integer and bool input are cast to float32."""
    X, _ = data
    Xd = (X * 100).astype(dtype) if dtype is not bool else X > 0
    np.testing.assert_array_equal(
        fitted.predict_proba(Xd), fitted.predict_proba(Xd.astype(np.float32))
    )


def test_float16_and_int_fit(data):
    X, y = data
    _clf().fit(X.astype(np.float16), y)
    _clf().fit((X * 100).astype(np.int32), y)


def test_nan_repaired_by_preprocessing_with_a_count(data):
    """Documented repair: NonFiniteRepair interpolates and reports how many values."""
    X, y = data
    bad = _with(_with(X.astype(np.float64), (0, 0, slice(3, 5)), np.nan), (2, 1, 9), np.inf)
    prep = make_preprocessing(64.0, h_freq=20.0)
    with pytest.warns(NonFiniteWarning, match=r"repaired 3 non-finite value\(s\)"):
        out = prep.fit_transform(bad)
    assert prep["repair"].n_repaired_ == 3 and np.isfinite(out).all()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NonFiniteWarning)
        pipe = make_preprocessing(64.0, h_freq=20.0)
        pipe.steps.append(("clf", _clf()))
        pipe.fit(bad, y)
        assert pipe.predict(bad).shape == (12,)


# ------------------------------------------------------------------------- Stage 1
def test_too_few_windows_for_stage1():
    """One window per trial: TLPPretrainer raises; EEGVIDClassifier warns, Stage 2 only."""
    X, y = planted_trials(n_trials=12, n_windows=1, window=WIN)
    with pytest.raises(ValueError, match="Stage 1 needs trials of at least 2 windows"):
        TLPPretrainer("EEGNetv4", **FAST).fit(X, y)
    clf = EEGVIDClassifier("EEGNetv4", **FAST)
    with pytest.warns(UserWarning, match="training Stage 2 only"):
        clf.fit(X, y)
    assert clf.stages_ == ["stage2"] and clf.pretrainer_ is None
    assert clf.predict(X).shape == (12,)


def test_pretrainer_predict_mismatch_and_misfit_pretrainer(data):
    X, y = data
    pre = TLPPretrainer("EEGNetv4", **FAST).fit(X, y)
    with pytest.raises(ValueError, match="X has 1 channels, but the estimator was fitted on 3"):
        pre.transform(X[:, :1])
    with pytest.raises(ValueError, match=r"pretrainer was fitted on 3 channels"):
        EEGVIDClassifier("EEGNetv4", pretrain=pre, **FAST).fit(X[:, :2], y)


# ----------------------------------------------------------------- grids and selection
def test_grid_shape_inconsistent_with_classes(data):
    X, y = data
    labels = np.array(["a", "b"])[y]
    with pytest.raises(ValueError, match=r"grid_shape=\(1, 2\) has 2 cells, so y must hold"):
        _clf(grid_shape=(1, 2)).fit(X, labels)


@pytest.fixture(scope="module")
def selector():
    rng = np.random.default_rng(0)
    y = np.repeat(np.arange(4), 10)
    X = rng.normal(size=(40, 2)) + 3 * np.c_[y // 2, y % 2]
    return CandidateSelector(LogisticRegression(), grid_shape=(2, 2)).fit(X, y), X


SELECTION_CASES = [
    pytest.param(
        lambda s, X: s.predict(X[:2], [[0, 4], [1]]),
        r"Candidate cells \[4\] of trial 0 are outside the 2x2 grid",
        id="outside-grid",
    ),
    pytest.param(
        lambda s, X: s.predict(X[:2], [[0, -1], [1]]), "outside the 2x2 grid", id="negative-cell"
    ),
    pytest.param(
        lambda s, X: s.predict(X[:3], [[0, 1], [1, 2]]),
        "candidates has 2 entries but X has 3 trials",
        id="candidates-count",
    ),
    pytest.param(lambda s, X: s.predict(X[:1], [[]]), "has no candidates", id="no-candidates"),
    pytest.param(
        lambda s, X: s.predict(X[:1], [[0.5, 1]]), "must be integers", id="non-integer-cells"
    ),
    pytest.param(
        lambda s, X: s.score(X[:2], [0, 5], [[0, 1], [1, 2]]),
        r"y_object\[1\] = 5 but trial 1 has 2 candidates",
        id="y-object",
    ),
    pytest.param(
        lambda s, X: CandidateSelector(LogisticRegression(), grid_shape=(1, 1)).fit(
            X, np.arange(len(X)) % 2
        ),
        "at least 2 cells",
        id="grid-too-small",
    ),
    pytest.param(
        lambda s, X: CandidateSelector(LogisticRegression(), grid_shape=(1, 3)).fit(
            X, np.arange(len(X)) % 4
        ),
        r"classes_ \[3\] are outside the 1x3 grid",
        id="classes-outside-grid",
    ),
]


@pytest.mark.parametrize(("call", "match"), SELECTION_CASES)
def test_selection_rejects_bad_candidates(selector, call, match):
    sel, X = selector
    with pytest.raises(ValueError, match=match):
        call(sel, X)


def test_masks_of_the_wrong_size(selector):
    sel, X = selector
    masks = np.zeros((2, 6, 8), dtype=bool)
    masks[0, :2, :2] = masks[1, 4:, 6:] = True
    with pytest.raises(ValueError, match=r"masks are 6x8 pixels but the image is 12x16"):
        masks_to_cells(masks, (2, 2), image_shape=(12, 16))
    with pytest.raises(ValueError, match="Wrap a single mask"):
        masks_to_cells(masks[0], (2, 2))
    with pytest.raises(ValueError, match="Mask of object 1 is empty"):
        masks_to_cells(np.stack([masks[0], np.zeros_like(masks[0])]), (2, 2))
    image = np.zeros((12, 16, 3), dtype=np.uint8)
    wrong = CandidateSelector(sel.decoder_, grid_shape=(2, 2), segmenter=lambda im: masks).fit(X)
    with pytest.raises(ValueError, match="Segmenter output for trial 0: The masks are 6x8"):
        wrong.predict(X[:1], [image])


# --------------------------------------------------------------------------- data files
def test_missing_data_folder(tmp_path, monkeypatch):
    with pytest.raises(FileNotFoundError, match="No data folder found; looked at: .*nowhere"):
        data_dir(tmp_path / "nowhere")
    monkeypatch.setenv("SKEEGVID_DATA", str(tmp_path / "unset"))
    with pytest.raises(FileNotFoundError, match="SKEEGVID_DATA"):
        data_dir(subfolder="bciciv2b")
    with pytest.raises(FileNotFoundError, match="No data folder found"):
        load_bciciv2b(subjects=1, sessions="01T", path=tmp_path / "nowhere")
    (tmp_path / "bciciv2b").mkdir()
    with pytest.raises(FileNotFoundError, match=r"B0101T.mat \(subject 1, session 01T\) not found"):
        load_bciciv2b(subjects=1, sessions="01T", path=tmp_path)
    with pytest.raises(ValueError, match=r"subjects are 1..9, got \[12\]"):
        load_bciciv2b(subjects=12, path=tmp_path)


def test_corrupt_data_file(tmp_path):
    from scipy.io import savemat

    folder = tmp_path / "bciciv2b"
    folder.mkdir()
    (folder / "B0101T.mat").write_bytes(b"MATLAB 5.0 MAT-file, garbage" + b"\x00" * 50)
    with pytest.raises(ValueError, match="Could not read .*B0101T.mat as a MATLAB file"):
        load_bciciv2b(subjects=1, sessions="01T", path=tmp_path)
    savemat(folder / "B0101T.mat", {"data": np.zeros((10, 3, 4)), "label": np.ones(4)})
    with pytest.raises(ValueError, match=r"'data' should be \(1000 samples, 3 channels"):
        load_bciciv2b(subjects=1, sessions="01T", path=tmp_path)
    savemat(folder / "B0101T.mat", {"data": np.zeros((1000, 3, 4)), "label": [1, 2, 3, 1]})
    with pytest.raises(ValueError, match=r"'label' should hold one value in \{1, 2\}"):
        load_bciciv2b(subjects=1, sessions="01T", path=tmp_path)
    savemat(folder / "B0101T.mat", {"other": np.zeros(3)})
    with pytest.raises(ValueError, match="lacks the 'data'"):
        load_bciciv2b(subjects=1, sessions="01T", path=tmp_path)


# ------------------------------------------------------------ property: contexts, collate
@settings(max_examples=150, deadline=None)
@given(
    counts=st.lists(st.integers(-1, 6), min_size=0, max_size=5),
    n_history=st.integers(-1, 6),
    include_last=st.booleans(),
)
def test_contexts_and_collate_raise_only_documented_errors(counts, n_history, include_last):
    try:
        ctx = make_contexts(counts, n_history, include_last=include_last)
    except ValueError as err:
        assert "n_history" in str(err) or "negative" in str(err)
        return
    counts = np.asarray(counts, dtype=np.int64)
    starts = np.concatenate([[0], np.cumsum(counts)])
    lo, hi = starts[ctx.event], starts[ctx.event + 1]
    # every index stays inside its own event
    assert np.all((ctx.history >= lo[:, None]) & (ctx.history < hi[:, None]))
    assert np.all((ctx.current >= lo) & (ctx.current < hi))
    has = ctx.target >= 0
    assert np.all(ctx.target[has] == ctx.current[has] + 1) and np.all(ctx.target[has] < hi[has])
    assert include_last or np.all(has)
    assert len(ctx.current) == (counts.sum() if include_last else np.maximum(counts - 1, 0).sum())
    if not len(counts):
        return
    bank = np.arange(counts.sum() * 2, dtype=np.float32).reshape(-1, 2, 1)
    ds = EventDataset(bank, counts, labels=np.arange(len(counts)) % 2)
    batch, labels = EventCollator(n_history, include_last)([ds[i] for i in range(len(ds))])
    assert len(labels) == len(batch) == len(ctx.current)
    torch.testing.assert_close(batch.history, torch.from_numpy(ctx.history))


@settings(max_examples=100, deadline=None)
@given(
    n_samples=st.integers(0, 50),
    events=st.lists(st.tuples(st.integers(-5, 60), st.integers(0, 40)), max_size=4),
    window=st.integers(-1, 12),
)
def test_cut_events_raises_only_documented_errors(n_samples, events, window):
    data = np.zeros((2, n_samples))
    onsets = [o for o, _ in events]
    durations = [d for _, d in events]
    try:
        windows, counts, kept = cut_events(
            data, onsets, durations, list(range(len(events))), window
        )
    except ValueError as err:
        assert str(err)
        return
    assert windows.shape == (counts.sum(), 2, window)
    assert np.all(counts >= 1) and len(kept) == len(counts)


def test_cut_events_rejects_negative_durations():
    with pytest.raises(ValueError, match="negative"):
        cut_events(np.zeros((2, 10)), [5], [-1], ["a"], 1)
