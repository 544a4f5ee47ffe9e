"""Tests of candidate-constrained target selection, :mod:`skeegvid.selection.selector` (SPEC §8)."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.base import BaseEstimator, ClassifierMixin, clone
from sklearn.linear_model import LogisticRegression
from sklearn.neighbors import KNeighborsClassifier

from skeegvid.datasets.scenes import simulate_scene
from skeegvid.selection import CandidateSelector, ClassicalSegmenter, masks_to_cells

N_CELLS = 48


class TrialOnlyDecoder(ClassifierMixin, BaseEstimator):
    """A decoder whose scores ARE its input, without window methods.

    ``X`` is ``(n_trials, n_windows, n_classes)``: window scores; trial scores
    are their mean. ``classes`` sets ``classes_``.
    """

    def __init__(self, classes=None):
        self.classes = classes

    def fit(self, X, y=None):
        self.classes_ = np.arange(N_CELLS) if self.classes is None else np.asarray(self.classes)
        return self

    def decision_function(self, X):
        return np.asarray(X).mean(axis=1)


class PlantedDecoder(TrialOnlyDecoder):
    """Planted trial AND window scores (the window methods of the decoder contract)."""

    def decision_function_windows(self, X):
        X = np.asarray(X)
        return X.reshape(-1, X.shape[-1])

    def window_trial_index(self, X):
        X = np.asarray(X)
        return np.repeat(np.arange(X.shape[0]), X.shape[1])


def random_candidates(rng, n_trials, n_objects=4, n_cells=N_CELLS):
    return [rng.choice(n_cells, size=n_objects, replace=False) for _ in range(n_trials)]


# ---------------------------------------------------------------- selection core
def test_selection_equals_brute_force_and_only_candidates(rng):
    n_trials = 200
    X = rng.normal(size=(n_trials, 3, N_CELLS))
    sizes = rng.integers(1, 9, n_trials)  # varying numbers of candidates
    cands = [rng.choice(N_CELLS, size=s, replace=False) for s in sizes]
    sel = CandidateSelector(PlantedDecoder()).fit(X, None)
    chosen = sel.predict(X, cands)
    trial_scores = X.mean(axis=1)
    for i in range(n_trials):
        assert 0 <= chosen[i] < sizes[i]
        best = max(range(sizes[i]), key=lambda j: trial_scores[i, cands[i][j]])
        assert chosen[i] == best
    scores = sel.decision_function(X, cands)
    assert [len(s) for s in scores] == sizes.tolist()
    np.testing.assert_allclose(scores[5], trial_scores[5, cands[5]])
    # Per window: brute force on each window's own scores.
    chosen_w = sel.predict_windows(X, cands)
    assert chosen_w.shape == (n_trials * 3,)
    for w, (i, k) in enumerate(np.ndindex(n_trials, 3)):
        assert chosen_w[w] == int(np.argmax(X[i, k, cands[i]]))


def test_random_scores_give_chance_and_planted_decoder_beats_it():
    rng = np.random.default_rng(1)
    n_trials, n_objects = 4000, 4
    cands = random_candidates(rng, n_trials, n_objects)
    truth = rng.integers(0, n_objects, n_trials)
    X = rng.normal(size=(n_trials, 2, N_CELLS))
    sel = CandidateSelector(PlantedDecoder()).fit(X, None)
    chance = sel.chance_level(cands)
    assert chance == pytest.approx(1 / n_objects)
    assert sel.score(X, truth, cands) == pytest.approx(chance, abs=0.03)
    assert sel.score_windows(X, truth, cands) == pytest.approx(chance, abs=0.03)
    # Plant a bump at the true object's cell.
    planted = X.copy()
    for i in range(n_trials):
        planted[i, :, cands[i][truth[i]]] += 1.5
    assert sel.score(planted, truth, cands) > 0.75
    assert sel.score_windows(planted, truth, cands) > 0.6
    assert sel.score(planted, truth, cands) > sel.score_windows(planted, truth, cands)


def test_duplicate_cells_tie_lowest_index_and_cell_scoring(rng):
    X = rng.normal(size=(3, 1, N_CELLS))
    X[:, :, 7] = 10.0
    sel = CandidateSelector(PlantedDecoder()).fit(X, None)
    cands = [[3, 7, 7], [7, 7], [1, 2, 7]]
    np.testing.assert_array_equal(sel.predict(X, cands), [1, 0, 2])
    # Object 2 of trial 0 shares the winning cell: its cell has the top score.
    assert sel.score(X, [2, 1, 2], cands) == 1.0
    assert sel.chance_level(cands) == pytest.approx(np.mean([1 / 2, 1, 1 / 3]))


def test_broadcast_single_candidate_set_and_masks(rng):
    X = rng.normal(size=(5, 1, N_CELLS))
    sel = CandidateSelector(PlantedDecoder()).fit(X, None)
    single = [4, 20, 33]
    expected = np.argmax(X[:, 0][:, single], axis=1)
    np.testing.assert_array_equal(sel.predict(X, single), expected)
    np.testing.assert_array_equal(sel.predict(X, np.array(single)), expected)
    # The same candidates as masks on a 60x80 image (10x10 cells).
    masks = np.zeros((3, 60, 80), dtype=bool)
    for j, cell in enumerate(single):
        r, c = divmod(cell, 8)
        masks[j, r * 10 + 2 : r * 10 + 8, c * 10 + 1 : c * 10 + 9] = True
    np.testing.assert_array_equal(sel.predict(X, masks), expected)
    np.testing.assert_array_equal(sel.predict(X, [masks] * 5), expected)
    np.testing.assert_array_equal(sel.predict(X, np.stack([masks] * 5)), expected)
    np.testing.assert_array_equal(sel.predict(X, [single] * 5), expected)


def test_fit_clones_or_adopts_fitted_decoder_and_real_classifiers():
    rng = np.random.default_rng(0)
    cells = np.array([0, 5, 13, 30, 47])
    y = np.repeat(cells, 30)
    centres = rng.normal(scale=4.0, size=(len(cells), 3))
    X = centres[np.searchsorted(cells, y)] + rng.normal(size=(len(y), 3))
    template = LogisticRegression(max_iter=500)
    sel = CandidateSelector(template).fit(X, y)
    assert sel.decoder_ is not template and not hasattr(template, "classes_")
    assert sel.n_cells_ == 48
    # Candidates {true cell, another}: a good decoder selects the true one.
    other = np.where(y == 47, 0, 47)
    cands = [[o, t] for o, t in zip(other, y, strict=True)]
    assert sel.score(X, np.ones(len(y), dtype=int), cands) > 0.95
    full = sel.cell_scores(X)
    assert full.shape == (len(y), 48)
    assert np.isnan(full[:, 1]).all() and np.isfinite(full[:, cells]).all()
    # An already fitted decoder is used as is.
    fitted = LogisticRegression(max_iter=500).fit(X, y)
    sel2 = CandidateSelector(fitted).fit(X[:3], y[:3])
    assert sel2.decoder_ is fitted
    # predict_proba-only decoder (log-probabilities).
    knn = CandidateSelector(KNeighborsClassifier(5)).fit(X, y)
    proba = knn.decoder_.predict_proba(X)
    col = {c: k for k, c in enumerate(knn.decoder_.classes_)}
    expected = [int(np.argmax([proba[i, col[c]] for c in cands[i]])) for i in range(len(y))]
    np.testing.assert_array_equal(knn.predict(X, cands), expected)
    # Binary decoder: 1-D decision_function is handled.
    mask = np.isin(y, [5, 30])
    binary = CandidateSelector(LogisticRegression()).fit(X[mask], y[mask])
    pred = binary.predict(X[mask], [30, 5])
    np.testing.assert_array_equal(np.where(pred == 0, 30, 5), binary.decoder_.predict(X[mask]))
    # clone works on the selector (sklearn contract).
    assert clone(sel).get_params()["grid_shape"] == (6, 8)
    # Candidates outside the decoder's classes.
    with pytest.raises(ValueError, match="not among the decoder's classes_"):
        sel.predict(X[:2], [0, 1])


def test_decoder_class_and_grid_validation(rng):
    X = rng.normal(size=(4, 1, 10))
    with pytest.raises(ValueError, match="outside the 6x8 grid"):
        CandidateSelector(PlantedDecoder(classes=np.arange(40, 50))).fit(X, None)
    with pytest.raises(ValueError, match="grid-cell indices"):
        CandidateSelector(PlantedDecoder(classes=np.array(["a", "b"]))).fit(X, None)
    with pytest.raises(ValueError, match="y"):
        CandidateSelector(LogisticRegression()).fit(X[:, 0], None)
    with pytest.raises(ValueError, match="grid_shape"):
        CandidateSelector(PlantedDecoder(), grid_shape=(6, 8, 2)).fit(X, None)


def test_bad_candidates_raise_clear_errors(rng):
    X = rng.normal(size=(3, 2, N_CELLS))
    sel = CandidateSelector(PlantedDecoder()).fit(X, None)
    with pytest.raises(ValueError, match=r"\[48\] of trial 1 are outside the 6x8 grid"):
        sel.predict(X, [[0, 1], [2, 48], [3]])
    with pytest.raises(ValueError, match=r"\[-1\]"):
        sel.predict(X, [-1, 3])
    with pytest.raises(ValueError, match="2 entries but X has 3 trials"):
        sel.predict(X, [[0, 1], [2, 3]])
    with pytest.raises(ValueError, match="2 entries but X has 3 trials"):
        sel.predict_windows(X, [[0, 1], [2, 3]])
    with pytest.raises(ValueError, match="Trial 2 has no candidates"):
        sel.predict(X, [[0, 1], [2, 3], []])
    with pytest.raises(ValueError, match="must be integers"):
        sel.predict(X, [0.5, 3])
    with pytest.raises(ValueError, match="object 0 is empty"):
        sel.predict(X, np.zeros((2, 12, 16), dtype=bool))
    with pytest.raises(ValueError, match=r"y_object\[1\] = 2 but trial 1 has 2 candidates"):
        sel.score(X, [0, 2, 0], [[0, 1], [2, 3], [4, 5]])
    with pytest.raises(ValueError, match="one candidate index per trial"):
        sel.score(X, [0, 1], [[0, 1], [2, 3], [4, 5]])
    with pytest.raises(TypeError, match="candidates must be a list"):
        sel.predict(X, {"a": 1})


def test_segmenter_masks_of_wrong_size_raise(rng):
    scene = simulate_scene(n_objects=2, random_state=0)

    def bad_segmenter(image):
        return np.ones((2, image.shape[0] // 2, image.shape[1]), dtype=bool)

    X = rng.normal(size=(1, 1, N_CELLS))
    sel = CandidateSelector(PlantedDecoder(), segmenter=bad_segmenter).fit(X, None)
    with pytest.raises(ValueError, match="masks are 120x320 pixels but the image is 240x320"):
        sel.predict(X, [scene.image])


def test_window_methods_required_for_window_selection(rng):
    X = rng.normal(size=(3, 2, N_CELLS))
    sel = CandidateSelector(TrialOnlyDecoder()).fit(X, None)
    assert sel.predict(X, [1, 2]).shape == (3,)
    with pytest.raises(AttributeError, match="Per-window selection is unavailable"):
        sel.predict_windows(X, [1, 2])
    with pytest.raises(AttributeError, match="Per-window selection is unavailable"):
        sel.score_windows(X, [0, 0, 0], [1, 2])


def test_default_decoder_needs_eegvid_classifier():
    try:
        from skeegvid.classifier import EEGVIDClassifier  # noqa: F401
    except ImportError:
        with pytest.raises(ImportError, match="EEGVIDClassifier"):
            CandidateSelector().fit(np.zeros((2, 4, 256)), [0, 1])
    else:
        pytest.skip("EEGVIDClassifier exists; fitting it is out of this file's time budget.")


def test_selection_from_images_with_classical_segmenter():
    rng = np.random.default_rng(5)
    scenes = [simulate_scene(n_objects=3, random_state=s) for s in range(4)]
    targets = rng.integers(0, 3, len(scenes))
    X = rng.normal(scale=0.1, size=(len(scenes), 1, N_CELLS))
    for i, (scene, t) in enumerate(zip(scenes, targets, strict=True)):
        X[i, 0, scene.cells[t]] += 5.0
    sel = CandidateSelector(PlantedDecoder(), segmenter=ClassicalSegmenter()).fit(X, None)
    images = [s.image for s in scenes]
    chosen = sel.predict(X, images)
    # Segmenter order may differ from the simulator's: compare cells.
    found = [masks_to_cells(ClassicalSegmenter().segment(im)) for im in images]
    assert [f[c] for f, c in zip(found, chosen, strict=True)] == [
        s.cells[t] for s, t in zip(scenes, targets, strict=True)
    ]
    assert sel.chance_level(images) == pytest.approx(1 / 3)


# ---------------------------------------------------------------- end to end
def test_end_to_end_simulated_session():
    pytest.importorskip("skeegvid.datasets.simulated")
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import FunctionTransformer, StandardScaler

    from skeegvid.datasets.scenes import simulate_selection_session

    session = simulate_selection_session(
        n_trials=60, n_train_trials=192, random_state=0, signal_strength=2.0, n_days=1
    )
    assert len(session.X) == 60 and len(session.scenes) == 60
    for scene, t, y in zip(session.scenes, session.target_object, session.y, strict=True):
        assert scene.cells[t] == y  # the EEG label is the target's cell
    decoder = make_pipeline(
        FunctionTransformer(_step_features),
        StandardScaler(),
        LogisticRegression(C=10, max_iter=2000),
    )
    sel = CandidateSelector(decoder, segmenter=ClassicalSegmenter()).fit(
        session.X_train, session.y_train
    )
    acc = sel.score(session.X, session.target_object, session.cells)
    assert acc > sel.chance_level(session.cells) + 0.2


def _step_features(X, sfreq=256.0):
    """Per channel: mean after the cue's saccade minus the first 100 ms (gaze offset)."""
    feats = []
    for x in X:
        x = np.asarray(x)
        step = x[:, int(0.4 * sfreq) :].mean(1) - x[:, : int(0.1 * sfreq)].mean(1)
        feats.append(np.r_[step, step[1] - step[0], step[0] + step[1]])
    return np.asarray(feats)
