"""Bad input: each category gets a clear, specific error, or a documented repair.

The categories are listed in docs/reliability.md ("Bad input"); every
``pytest.param`` id below is one of them.
"""

import re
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


# ---------------------------------------- estimator input faults (issue 39, items 9-12)
def _missing(kind, y):
    """Labels as pandas gives them when some are missing: trial 0's is."""
    import pandas as pd

    names = np.array(["left", "right"])[y]
    if kind == "object-nan":
        out = names.astype(object)
        out[0] = np.nan
    elif kind == "object-pd-na":
        out = names.astype(object)
        out[0] = pd.NA
    elif kind == "series-nan":
        out = pd.Series(names)
        out[0] = np.nan
    elif kind == "series-string-na":
        out = pd.Series(names, dtype="string")
        out[0] = pd.NA
    elif kind == "categorical-nan":
        out = pd.Series(pd.Categorical(names))
        out[0] = np.nan
    else:  # "series-float-nan"
        out = pd.Series(y.astype(float))
        out[0] = np.nan
    return out


MISSING = [
    "object-nan",
    "object-pd-na",
    "series-nan",
    "series-string-na",
    "categorical-nan",
    "series-float-nan",
]


@pytest.mark.parametrize("kind", MISSING)
@pytest.mark.parametrize(
    "make", [_clf, lambda: TLPPretrainer("EEGNetv4", **FAST)], ids=["clf", "pre"]
)
def test_missing_labels_raise_and_say_how_to_mark_unlabelled(data, kind, make):
    """A missing label is never a class ('nan') nor, silently, an unlabelled trial."""
    X, y = data
    with pytest.raises(ValueError, match=r"NaN or infinite labels \(1 of 12, e.g. trial 0") as err:
        make().fit(X, _missing(kind, y))
    assert "-1" in str(err.value) and "leave those trials out" in str(err.value)
    if kind != "series-float-nan":
        assert "None" in str(err.value)  # the object-array marker


def test_none_stays_the_documented_unlabelled_marker(data):
    X, y = data
    labels = np.array(["left", "right"])[y].astype(object)
    labels[0] = None
    with pytest.warns(UserWarning, match="1 unlabelled trial"):
        clf = _clf().fit(X, labels)
    assert clf.classes_.tolist() == ["left", "right"]


@pytest.mark.parametrize("value", [1e300, -1e300])
def test_a_scale_that_overflows_is_refused_naming_trial_and_channel(data, value):
    """Finite float64 values whose square overflows: ChannelStandardizer would
    zero that channel for every later input."""
    from skeegvid.preprocessing import ChannelStandardizer

    X = _with(data[0].astype(np.float64), (3, 1, 5), value)
    match = r"scale of channel 1 is not finite: its values reach .*\(trial 3\)"
    with pytest.raises(ValueError, match=match):
        ChannelStandardizer().fit(X)
    with pytest.raises(ValueError, match=match):
        ChannelStandardizer().fit(list(X))
    # With unlabelled trials, the statistics come from the labelled ones: same numbering.
    with pytest.raises(ValueError, match=match):
        ChannelStandardizer().fit(X, np.r_[-1, data[1][1:]])
    with pytest.raises(ValueError, match=r"channel 1 \(Cz\)"):
        ChannelStandardizer().fit(_epochs(X))


def test_values_beyond_float32_say_so(data, fitted):
    X, y = data
    X = _with(X.astype(np.float64), (3, 1, 5), 1e39)
    match = r"1 finite value\(s\) beyond the range of float32 .*1e\+39 in trial 3, channel 1"
    for call in (lambda: _clf().fit(X, y), lambda: fitted.predict(X)):
        with pytest.raises(ValueError, match=match) as err:
            call()
        assert "NonFiniteRepair" not in str(err.value)
    with pytest.raises(ValueError, match=r"1 finite .* \(and 1 NaN or infinite value\(s\)\)"):
        _clf().fit(_with(X, (0, 0, 0), np.nan), y)


@pytest.mark.parametrize("sfreq", [np.nan, np.inf, -np.inf, 0.0, -250.0])
def test_sfreq_must_be_finite_and_positive(data, sfreq):
    X, y = data
    match = r"sfreq must be a finite, positive number in Hz, got "
    for make in (
        lambda: EEGVIDClassifier("EEGNetv4", pretrain=False, sfreq=sfreq, verbose=0),
        lambda: TLPPretrainer("EEGNetv4", sfreq=sfreq, verbose=0),
    ):
        with pytest.raises(ValueError, match=match):
            make().fit(X, y)
    with pytest.raises(ValueError, match=match):
        make_preprocessing(sfreq)  # at once, not at fit
    from skeegvid.datasets import simulate_vig48

    with pytest.raises(ValueError, match=match):
        simulate_vig48(n_days=1, n_trials_per_day=2, sfreq=sfreq)


def _amplitude_warnings(method, *args) -> list[str]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        method(*args)
    return [str(w.message) for w in caught if "training data" in str(w.message)]


@pytest.mark.parametrize(
    ("factor", "multiply_by"), [(1e30, "1e-30"), (1e-6, "1e\\+06")], ids=["1e30", "volts"]
)
def test_predict_warns_on_amplitudes_orders_of_magnitude_off(fitted, data, factor, multiply_by):
    X, _ = data
    out = _amplitude_warnings(fitted.predict_proba, X.astype(np.float64) * factor)
    assert len(out) == 1
    assert re.search(rf"amplitudes are .* times those of the training data.*{multiply_by}", out[0])


def test_predict_names_single_wild_trials_and_flat_input(fitted, data):
    X, _ = data
    wild = _with(X.astype(np.float64), 4, X[4] * 1e6)
    (msg,) = _amplitude_warnings(fitted.predict, wild)
    assert re.search(r"2 of 24 window\(s\) \(trial\(s\) \[4\]\)", msg)
    (msg,) = _amplitude_warnings(fitted.predict, np.zeros_like(X))
    assert "the input is flat" in msg


def test_no_amplitude_warning_on_session_drift():
    """Another session (other noise, amplitudes x0.3 to x30, offsets) gives no warning;
    on the default path (random_state=None)."""
    X, y = planted_trials(n_trials=12, n_windows=2, window=WIN, seed=0)
    X_new, _ = planted_trials(n_trials=12, n_windows=2, window=WIN, seed=1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        clf = _clf(random_state=None).fit(X, y)
        pre = TLPPretrainer("EEGNetv4", **{**FAST, "random_state": None}).fit(X, y)
    assert clf.input_level_ > 0 and pre.input_level_ > 0
    for drifted in (X_new, X_new * 0.3, X_new * 3, X_new * 30, X_new + 50.0, X_new[:1]):
        assert not _amplitude_warnings(clf.predict, drifted)
        assert not _amplitude_warnings(pre.transform, drifted)
    assert _amplitude_warnings(pre.transform, X_new * 1e4)


def test_saved_models_keep_the_amplitude_check(fitted, data, tmp_path):
    from skeegvid.persistence import load, save

    X, _ = data
    again = load(save(fitted, tmp_path / "model"))
    assert again.input_level_ == fitted.input_level_
    assert _amplitude_warnings(again.predict, X * 1e30)


def test_epochs_bad_channels_are_left_out_at_fit_and_predict(data):
    """info['bads'] are not used (as in MNE's analyses), at fit and predict alike."""
    X, y = data
    bad = _epochs(X)
    bad.info["bads"] = ["Cz"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        clf = _clf().fit(bad, y)
        good = _clf().fit(_epochs(X[:, [0, 2]], ch_names=["C3", "C4"]), y)
    assert clf.n_chans_ == 2 and clf.ch_names_ == ["C3", "C4"]
    assert bad.info["bads"] == ["Cz"] and len(bad.ch_names) == 3  # the input is untouched
    np.testing.assert_array_equal(clf.predict_proba(bad), good.predict_proba(bad))
    with pytest.raises(ValueError, match=r"X has 3 channels, .* fitted on 2 \(\['C3', 'C4'\]\)"):
        clf.predict(X)
    other = _epochs(X)
    other.info["bads"] = ["C4"]
    match = r"\['C3', 'Cz'\] \(info\['bads'\] \['C4'\] left out.*interpolate_bads"
    with pytest.raises(ValueError, match=match):
        clf.predict(other)
    everything = _epochs(X)
    everything.info["bads"] = list(CH_NAMES)
    with pytest.raises(ValueError, match="Every channel of the Epochs is marked bad"):
        _clf().fit(everything, y)


def test_preprocessing_leaves_bad_channels_out_too(data):
    X, y = data
    bad = _epochs(X.astype(np.float64))
    bad.info["bads"] = ["Cz"]
    prep = make_preprocessing(64.0, h_freq=20.0)
    out = prep.fit_transform(bad)
    assert out.shape == (12, 2, X.shape[2]) and prep["standardize"].n_chans_ == 2
    repaired = prep["repair"].transform(bad)
    assert repaired.ch_names == ["C3", "C4"] and repaired.info["bads"] == []
