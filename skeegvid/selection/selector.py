"""Candidate-constrained target selection (method §8).

A scene image is divided into the decoder's ``(N, M)`` grid; each segmented
object is assigned to the cell that holds most of its mask's pixels
(:func:`masks_to_cells`). With candidate cells ``g(o_1) .. g(o_J)`` and EEG
scores ``l`` over all ``N * M`` cells, the chosen object is
``argmax_j l[g(o_j)]`` (:class:`CandidateSelector`). The segmenter only
proposes candidates; the EEG decides. Chance is ``1 / J``.

The selector wraps any fitted scikit-learn classifier whose ``classes_`` are
grid-cell indices and that has ``decision_function`` (or ``predict_proba``,
whose log is used). Per-window selection, the study's endpoint, needs the
decoder's window methods: ``decision_function_windows`` (or
``predict_proba_windows``) and ``window_trial_index``.
"""

from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator, clone
from sklearn.exceptions import NotFittedError
from sklearn.utils.validation import check_is_fitted

from .candidates import resolve_candidates
from .grid import _check_grid_shape, _is_int_like

__all__ = ["CandidateSelector"]


def _num_samples(X) -> int:
    from ..braindecode_data import n_trials

    if (count := n_trials(X)) is not None:  # a braindecode dataset: trials, not windows
        return count
    if hasattr(X, "shape") and len(getattr(X, "shape", ())) > 0:
        return int(X.shape[0])
    try:
        return len(X)
    except TypeError:
        raise TypeError(
            f"X must be an array or a list of trials, got {type(X).__name__}."
        ) from None


def _safe_log(proba) -> np.ndarray:
    proba = np.asarray(proba, dtype=np.float64)
    return np.log(np.clip(proba, np.finfo(np.float64).tiny, None))


class CandidateSelector(BaseEstimator):
    """Choose the target among candidate objects with an EEG decoder (method §8).

    The decoder scores every grid cell; the selector restricts those scores
    to the cells of the candidate objects and picks the best candidate:
    ``argmax_j l[g(o_j)]``.

    Parameters
    ----------
    decoder : sklearn classifier or None, default=None
        Any classifier on the user's ``X`` whose ``classes_`` are grid-cell
        indices (integers in ``0..N*M-1``) and that has ``decision_function``
        or ``predict_proba`` (its log is used; ``decision_function`` is
        preferred when both exist). An already fitted decoder is used as is
        by :meth:`fit`; an unfitted one is cloned and fitted. ``None`` means
        ``skeegvid.EEGVIDClassifier(grid_shape=grid_shape)``.
    grid_shape : (int, int), default=(6, 8)
        ``(N, M)`` grid shared by the decoder's labels and the scene images.
    segmenter : object with ``segment(image) -> masks``, optional
        Needed only when candidates are given as images (e.g.
        :class:`ClassicalSegmenter`, :class:`SAMSegmenter`). A plain callable
        ``image -> masks`` works too.

    Attributes
    ----------
    decoder_ : classifier
        The fitted decoder.
    n_cells_ : int
        ``N * M``.
    cell_columns_ : ndarray of shape (n_cells,)
        Column of each cell in the decoder's score matrix, ``-1`` for cells
        the decoder has no class for.

    Notes
    -----
    ``candidates`` (in :meth:`predict`, :meth:`score`, …) takes one of:

    * per trial, a list of cell indices (lengths may differ between trials),
      or a 2-D integer array ``(n_trials, J)``;
    * per trial, a boolean mask stack ``(J, H, W)`` (mapped with
      :func:`masks_to_cells`), or a 4-D array ``(n_trials, J, H, W)``;
    * per trial, an RGB image ``(H, W, 3)`` when a ``segmenter`` is set (it
      is segmented, then mapped), or a 4-D array ``(n_trials, H, W, 3)``;
    * a SINGLE candidate set (a flat list/1-D array of cells, one mask stack,
      or one image), which is broadcast to every trial.

    A 3-D array is read as an image when a segmenter is set, its last axis
    has length 3 and its dtype is not bool; otherwise as a mask stack.
    Two candidates in the same cell get the same score; the choice is then
    the lower index ``j``, and scoring counts a trial (window) correct when
    the chosen candidate's cell is the true object's cell, which is method §8's
    "the true object's cell has the top score among the candidates".

    Examples
    --------
    >>> from sklearn.linear_model import LogisticRegression
    >>> rng = np.random.default_rng(0)
    >>> y = np.repeat(np.arange(4), 20)
    >>> X = rng.normal(size=(80, 2)) + 3 * np.c_[y // 2, y % 2]
    >>> sel = CandidateSelector(LogisticRegression(), grid_shape=(2, 2)).fit(X, y)
    >>> sel.predict(X[:2], [[3, 0], [1, 2, 0]]).tolist()
    [1, 2]
    """

    def __init__(self, decoder=None, grid_shape=(6, 8), segmenter=None):
        self.decoder = decoder
        self.grid_shape = grid_shape
        self.segmenter = segmenter

    # ------------------------------------------------------------------ fit
    def fit(self, X, y=None):
        """Fit the decoder (or adopt an already fitted one).

        Parameters
        ----------
        X : array-like
            EEG trials in whatever form the decoder takes.
        y : array-like of shape (n_trials,), optional
            Cell labels, passed to the decoder's ``fit``. When the decoder is
            already fitted, ``X`` and ``y`` are ignored.

        Returns
        -------
        self : CandidateSelector
        """
        n_rows, n_cols = _check_grid_shape(self.grid_shape)
        decoder = self.decoder
        if decoder is None:
            decoder = self._default_decoder((n_rows, n_cols))
        if not hasattr(decoder, "fit"):
            raise TypeError(
                f"decoder must be a scikit-learn classifier, got {type(decoder).__name__}."
            )
        try:
            check_is_fitted(decoder)
            fitted = decoder
        except NotFittedError:
            fitted = clone(decoder).fit(X, y)
        if not (hasattr(fitted, "decision_function") or hasattr(fitted, "predict_proba")):
            raise TypeError(
                f"{type(fitted).__name__} has neither decision_function nor predict_proba; "
                "the selector needs per-cell scores."
            )
        classes = np.asarray(getattr(fitted, "classes_", None))
        n_cells = n_rows * n_cols
        if classes.ndim != 1 or classes.size < 2 or not _is_int_like(classes):
            raise ValueError(
                f"The decoder's classes_ must be grid-cell indices (integers in 0..{n_cells - 1}), "
                f"got {classes!r}."
            )
        classes = classes.astype(np.int64)
        bad = classes[(classes < 0) | (classes >= n_cells)]
        if bad.size:
            raise ValueError(
                f"The decoder's classes_ {bad.tolist()} are outside the {n_rows}x{n_cols} grid "
                f"(cells 0..{n_cells - 1})."
            )
        decoder_grid = getattr(fitted, "grid_shape", None)
        if decoder_grid is not None and tuple(decoder_grid) != (n_rows, n_cols):
            raise ValueError(
                f"The decoder uses grid_shape={tuple(decoder_grid)} but the selector "
                f"grid_shape={(n_rows, n_cols)}."
            )
        columns = np.full(n_cells, -1, dtype=np.int64)
        columns[classes] = np.arange(len(classes))
        self.decoder_ = fitted
        self.n_cells_ = n_cells
        self.cell_columns_ = columns
        return self

    @staticmethod
    def _default_decoder(grid_shape):
        try:
            import skeegvid

            cls = getattr(skeegvid, "EEGVIDClassifier", None)
            if cls is None:
                from skeegvid.classifier import EEGVIDClassifier as cls
        except ImportError as exc:
            raise ImportError(
                "decoder=None needs skeegvid.EEGVIDClassifier, which could not be imported; "
                "pass any fitted or unfitted scikit-learn classifier as decoder."
            ) from exc
        return cls(grid_shape=grid_shape)

    # --------------------------------------------------------------- scores
    def _scores(self, X, windows: bool) -> tuple[np.ndarray, np.ndarray | None]:
        """Decoder scores (n_rows, n_classes) and, for windows, each row's trial."""
        check_is_fitted(self, "decoder_")
        dec = self.decoder_
        n_classes = len(dec.classes_)
        trial_index = None
        if windows:
            has_scores = hasattr(dec, "decision_function_windows") or hasattr(
                dec, "predict_proba_windows"
            )
            if not has_scores or not hasattr(dec, "window_trial_index"):
                raise AttributeError(
                    f"Per-window selection is unavailable: {type(dec).__name__} lacks "
                    "decision_function_windows (or predict_proba_windows) and "
                    "window_trial_index. Use predict/score for trial-level selection."
                )
            if hasattr(dec, "decision_function_windows"):
                scores = np.asarray(dec.decision_function_windows(X), dtype=np.float64)
            else:
                scores = _safe_log(dec.predict_proba_windows(X))
            trial_index = np.asarray(dec.window_trial_index(X))
        elif hasattr(dec, "decision_function"):
            scores = np.asarray(dec.decision_function(X), dtype=np.float64)
        else:
            scores = _safe_log(dec.predict_proba(X))
        if scores.ndim == 1 and n_classes == 2:
            # Binary sklearn decision_function: positive favours classes_[1].
            scores = np.column_stack([-scores, scores]) / 2.0
        if scores.ndim != 2 or scores.shape[1] != n_classes:
            raise ValueError(
                f"The decoder returned scores of shape {scores.shape}; expected "
                f"(n, {n_classes}) for its {n_classes} classes."
            )
        if trial_index is not None and trial_index.shape != (len(scores),):
            raise ValueError(
                f"window_trial_index gave shape {trial_index.shape} for {len(scores)} windows."
            )
        return scores, trial_index

    def cell_scores(self, X) -> np.ndarray:
        """Decoder scores on the full grid, ``(n_trials, n_cells_)``.

        Cells the decoder has no class for are NaN. These are the scores the
        selection uses (``decision_function`` or log-probabilities).

        Parameters
        ----------
        X : array of shape (n_trials, n_chans, n_times), list of 2-D arrays, or mne.Epochs
            Trials, as in ``fit``.

        Returns
        -------
        ndarray of shape (n_trials, n_cells)
            ``n_cells = n_rows * n_cols``; NaN where the decoder has no class.
        """
        scores, _ = self._scores(X, windows=False)
        full = np.full((len(scores), self.n_cells_), np.nan)
        has = self.cell_columns_ >= 0
        full[:, has] = scores[:, self.cell_columns_[has]]
        return full

    # ----------------------------------------------------------- candidates
    def _resolve_candidates(self, candidates, n_trials: int | None) -> list[np.ndarray]:
        """Candidate cells per trial (list of int arrays), validated against the grid."""
        return resolve_candidates(
            candidates,
            n_trials,
            self.grid_shape,
            segmenter=self.segmenter,
            cell_columns=getattr(self, "cell_columns_", None),
        )

    # ------------------------------------------------------------- predict
    def _candidate_scores(self, scores: np.ndarray, cells: list[np.ndarray]) -> list[np.ndarray]:
        return [row[self.cell_columns_[c]] for row, c in zip(scores, cells, strict=True)]

    def decision_function(self, X, candidates) -> list[np.ndarray]:
        """Decoder scores of each trial's candidates.

        Parameters
        ----------
        X : array of shape (n_trials, n_chans, n_times), list of 2-D arrays, or mne.Epochs
            Trials, as in ``fit``.
        candidates : list of array-like of int, or one array-like of int
            Each trial's candidate cells (one set for all trials, or one per trial);
            see the class Notes.

        Returns
        -------
        scores : list of ndarray
            ``scores[i][j]`` is the score of candidate ``j`` of trial ``i``.
        """
        scores, _ = self._scores(X, windows=False)
        cells = self._resolve_candidates(candidates, len(scores))
        return self._candidate_scores(scores, cells)

    def predict(self, X, candidates) -> np.ndarray:
        """Index of the chosen candidate in each trial, ``(n_trials,)``.

        The choice is ``argmax_j`` of the decoder's scores at the candidates'
        cells (ties: the lowest ``j``). See the class Notes for ``candidates``.

        Parameters
        ----------
        X : array of shape (n_trials, n_chans, n_times), list of 2-D arrays, or mne.Epochs
            Trials, as in ``fit``.
        candidates : list of array-like of int, or one array-like of int
            Each trial's candidate cells (one set for all trials, or one per trial);
            see the class Notes.

        Returns
        -------
        ndarray of shape (n_trials,)
            Index of the chosen candidate in each trial's list.
        """
        return np.array(
            [int(np.argmax(s)) for s in self.decision_function(X, candidates)], dtype=np.int64
        )

    def _window_candidates(self, X, candidates):
        scores, trial_index = self._scores(X, windows=True)
        n_trials = _num_samples(X)
        if trial_index.size and (trial_index.min() < 0 or trial_index.max() >= n_trials):
            raise ValueError("window_trial_index refers to trials outside X.")
        cells = self._resolve_candidates(candidates, n_trials)
        return scores, trial_index, cells

    def predict_windows(self, X, candidates) -> np.ndarray:
        """Chosen candidate for every window, ``(n_windows_total,)``.

        Windows are in the decoder's order (trial by trial); each window uses
        its trial's candidates. Needs the decoder's window methods.

        Parameters
        ----------
        X : array of shape (n_trials, n_chans, n_times), list of 2-D arrays, or mne.Epochs
            Trials, as in ``fit``.
        candidates : list of array-like of int, or one array-like of int
            Each trial's candidate cells (one set for all trials, or one per trial);
            see the class Notes.

        Returns
        -------
        ndarray of shape (n_windows_total,)
            Index of the chosen candidate, per window.
        """
        scores, trial_index, cells = self._window_candidates(X, candidates)
        cols = self.cell_columns_
        return np.array(
            [
                int(np.argmax(row[cols[cells[t]]]))
                for row, t in zip(scores, trial_index, strict=True)
            ],
            dtype=np.int64,
        )

    # --------------------------------------------------------------- score
    def _check_y_object(self, y_object, cells: list[np.ndarray]) -> np.ndarray:
        y_object = np.asarray(y_object)
        if y_object.shape != (len(cells),):
            raise ValueError(
                f"y_object must hold one candidate index per trial ({len(cells)}), got shape "
                f"{y_object.shape}."
            )
        if not _is_int_like(y_object):
            raise ValueError("y_object must hold integer candidate indices.")
        y_object = y_object.astype(np.int64)
        sizes = np.array([len(c) for c in cells])
        bad = np.flatnonzero((y_object < 0) | (y_object >= sizes))
        if bad.size:
            i = int(bad[0])
            raise ValueError(
                f"y_object[{i}] = {y_object[i]} but trial {i} has {sizes[i]} candidates."
            )
        return y_object

    def score(self, X, y_object, candidates) -> float:
        """Trial-level selection accuracy.

        Parameters
        ----------
        X : array-like
            EEG trials.
        y_object : array-like of shape (n_trials,)
            Index of the true object among each trial's candidates.
        candidates
            See the class Notes.

        Returns
        -------
        accuracy : float
            Fraction of trials whose chosen candidate is in the true object's cell.
        """
        scores, _ = self._scores(X, windows=False)
        cells = self._resolve_candidates(candidates, len(scores))
        y_object = self._check_y_object(y_object, cells)
        chosen = [int(np.argmax(s)) for s in self._candidate_scores(scores, cells)]
        hits = [c[j] == c[t] for c, j, t in zip(cells, chosen, y_object, strict=True)]
        return float(np.mean(hits))

    def score_windows(self, X, y_object, candidates) -> float:
        """Window-level selection accuracy, the endpoint of method §8.

        Windows whose true object's cell has the top score among the
        candidates, divided by all windows. ``y_object`` is per trial
        ``(n_trials,)`` and applies to every window of the trial.

        Parameters
        ----------
        X : array of shape (n_trials, n_chans, n_times), list of 2-D arrays, or mne.Epochs
            Trials, as in ``fit``.
        y_object : array-like of shape (n_trials,)
            Index of the true object among each trial's candidates.
        candidates : list of array-like of int, or one array-like of int
            Each trial's candidate cells (one set for all trials, or one per trial);
            see the class Notes.

        Returns
        -------
        float
            The fraction of windows whose chosen candidate is the true object.
        """
        scores, trial_index, cells = self._window_candidates(X, candidates)
        y_object = self._check_y_object(y_object, cells)
        cols = self.cell_columns_
        hits = []
        for row, t in zip(scores, trial_index, strict=True):
            c = cells[t]
            hits.append(c[int(np.argmax(row[cols[c]]))] == c[y_object[t]])
        if not hits:
            raise ValueError("The decoder returned no windows.")
        return float(np.mean(hits))

    def chance_level(self, candidates, n_trials: int | None = None) -> float:
        """Chance selection accuracy: the mean over trials of ``1 / J_i``.

        ``J_i`` counts trial ``i``'s distinct candidate cells (its number of
        candidates when they are in distinct cells, the usual case). Needs
        no fitted decoder; a single candidate set gives ``1 / J``.

        Parameters
        ----------
        candidates : list of array-like of int, or one array-like of int
            Each trial's candidate cells (one set for all trials, or one per trial);
            see the class Notes.
        n_trials : int, optional
            Number of trials when ``candidates`` is one set for all trials.

        Returns
        -------
        float
            The mean over trials of ``1 / J_i``.
        """
        cells = self._resolve_candidates(candidates, n_trials)
        return float(np.mean([1.0 / len(np.unique(c)) for c in cells]))
