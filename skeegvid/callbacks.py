"""skorch callbacks of skeegvid: the EMA target update, selection scores, checkpoints.

:class:`EMAUpdate` moves the EMA target encoder after every optimiser step
(method §5). :class:`SelectionScore` writes the per-epoch score that Stage 1's
early stopping watches. :class:`TrainingCheckpoint` makes long fits resumable.

skorch's ``Checkpoint`` / ``LoadInitState`` restore the weights, the
optimiser and the history, but not the random number generators, the
early-stopping state or the number of epochs left, so a resumed fit does not
reach the result of an uninterrupted one. :class:`TrainingCheckpoint` saves
all of it after every ``every`` epochs and, when the same fit is started
again, picks up where it stopped::

    ckpt = TrainingCheckpoint("runs/subject1")
    clf = EEGVIDClassifier("EEGNetv4", random_state=0, callbacks=[ckpt])
    clf.fit(X, y)   # interrupted (crash, pre-emption, Ctrl-C) ...
    clf.fit(X, y)   # ... the same call again resumes: same result as one run

The checkpoint is a ``torch.save`` file holding only tensors, numbers,
strings and containers, read back with ``torch.load(weights_only=True)``.
"""

from __future__ import annotations

import hashlib
import json
import os
import random
from pathlib import Path

import numpy as np
import torch
from skorch.callbacks import Callback

__all__ = ["CriterionOptions", "EMAUpdate", "SelectionScore", "TrainingCheckpoint"]

_FORMAT = 1


def _plain(value):
    """``value`` made of tensors, numbers, strings and containers, or raise TypeError."""
    if isinstance(value, np.generic):  # before float: np.float64 subclasses float
        return value.item()
    if value is None or isinstance(value, (bool, int, float, str, torch.Tensor)):
        return value
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        # plain list / tuple, never the subclass (a skorch History is a list): the
        # file is read with torch.load(weights_only=True), which knows no other class
        return (list if isinstance(value, list) else tuple)(_plain(v) for v in value)
    raise TypeError(type(value).__name__)


def _is_state_field(cb, key) -> bool:
    """Whether ``key`` is a training-state field of ``cb`` that a checkpoint may restore.

    Only what :meth:`TrainingCheckpoint._callback_states` writes, for a field
    the callback already has (set by its ``initialize`` or ``on_train_begin``,
    which run before the checkpoint's): a fitted attribute (``name_``, not
    private), never a constructor parameter (a path, a patience, a monitor:
    settings), a property or a method.
    """
    if not (isinstance(key, str) and key.isidentifier() and key.endswith("_")):
        return False
    if key.startswith("_") or key in cb.get_params(deep=False) or hasattr(type(cb), key):
        return False
    return key in vars(cb)


def _json_default(value):
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")


def _data_fingerprint(dataset) -> str:
    """Hash of the training data (the windows, counts, labels and events of an EventDataset)."""
    h = hashlib.blake2b(digest_size=16)
    for name in ("windows", "n_windows", "labels", "events"):
        value = getattr(dataset, name, None)
        if value is None:
            continue
        arr = value.numpy() if isinstance(value, torch.Tensor) else np.asarray(value)
        h.update(name.encode())
        h.update(str(arr.shape).encode())
        h.update(np.ascontiguousarray(arr).tobytes())
    if not hasattr(dataset, "windows"):
        h.update(str(len(dataset)).encode())
    return h.hexdigest()


class EMAUpdate(Callback):
    """Update the EMA target encoder after every optimiser step.

    skorch notifies ``on_batch_end`` after ``optimizer.step()``, so each
    training batch is followed by exactly one EMA step.

    Parameters
    ----------
    decay : float, default=0.995
    """

    def __init__(self, decay: float = 0.995):
        self.decay = decay

    def on_batch_end(self, net, batch=None, training=None, **kwargs):  # noqa: D102
        if training and hasattr(net.module_, "update_target"):
            net.module_.update_target(self.decay)


class SelectionScore(Callback):
    """Record ``<prefix>_selection``: a per-epoch score computed from the epoch's terms.

    Runs after the per-term scorers (which write the epoch means
    ``valid_<term>``) and before early stopping, which monitors the score.

    Parameters
    ----------
    score : callable
        ``score(terms: dict[str, float]) -> float`` (lower is better); ``terms``
        holds the epoch's ``<term>`` and the first epoch's ``start_<term>``, e.g.
        :meth:`skeegvid.nn.objectives.Stage1Criterion.selection_score` of the
        criterion class bound to the fit's weights.
    terms : list of str
        The term names passed to ``score`` (read as ``<prefix>_<term>``).
    prefix : {"valid", "train"}, default="valid"
    """

    def __init__(self, score, terms, prefix: str = "valid"):
        self.score = score
        self.terms = terms
        self.prefix = prefix

    def on_epoch_end(self, net, **kwargs):
        """Write the score of the epoch that just ended.

        Parameters
        ----------
        net : skorch.NeuralNet
            The network being trained.
        **kwargs
            skorch's callback arguments (unused).
        """
        row, first = net.history[-1], net.history[0]
        values = {t: row.get(f"{self.prefix}_{t}") for t in self.terms}
        # the first epoch's terms too, for rules that watch a term rise (read from the
        # history, so a resumed fit sees the same values)
        values.update({f"start_{t}": first.get(f"{self.prefix}_{t}") for t in self.terms})
        net.history.record(f"{self.prefix}_selection", float(self.score(values)))


class CriterionOptions(Callback):
    """Set options of the fit's criterion when training begins.

    For the criterion's options that no estimator parameter reaches, e.g.
    ``label_smoothing`` of :class:`~skeegvid.nn.objectives.Stage1Criterion`
    and :class:`~skeegvid.nn.objectives.Stage2Criterion`, or Stage 1's
    ``selection_cls_weight`` / ``selection_cls_rise``. When an option's name
    starts with ``selection_``, the fit's :class:`SelectionScore` callbacks
    then score with this criterion (built with the same weights as theirs).

    Parameters
    ----------
    **options
        Attribute names of the criterion and their values.

    Raises
    ------
    ValueError
        When training begins, if the criterion has no such attribute.
    """

    def __init__(self, **options):
        self.options = options

    def get_params(self, deep: bool = True) -> dict:
        """The options (what ``clone`` rebuilds the callback from).

        Parameters
        ----------
        deep : bool, default=True
            Unused (no nested objects).

        Returns
        -------
        dict
        """
        return dict(self.options)

    def set_params(self, **params) -> CriterionOptions:
        """Add or change options.

        Parameters
        ----------
        **params
            Attribute names of the criterion and their values.

        Returns
        -------
        self : CriterionOptions
        """
        self.options.update(params)
        return self

    def on_train_begin(self, net, **kwargs) -> None:
        """Set the options on ``net.criterion_``.

        Parameters
        ----------
        net : skorch.NeuralNet
            The network being trained.
        **kwargs
            skorch's callback arguments (unused).
        """
        criterion = net.criterion_
        unknown = sorted(k for k in self.options if not hasattr(criterion, k))
        if unknown:
            raise ValueError(f"{type(criterion).__name__} has no option {', '.join(unknown)}.")
        for name, value in self.options.items():
            setattr(criterion, name, value)
        if any(k.startswith("selection_") for k in self.options):
            for _, cb in net.callbacks_:
                if isinstance(cb, SelectionScore):
                    cb.score = criterion.selection_score


class TrainingCheckpoint(Callback):
    """Save the whole training state every few epochs; resume an interrupted fit.

    Saved: the network and optimiser ``state_dict``, the history, the torch /
    CUDA / numpy / Python random states, the state of the other callbacks
    (early stopping's counter, best score and best weights) and the number
    of epochs done. On ``fit``, when ``resume`` is True and a checkpoint of
    the same training run exists (same data, same network shapes), it is
    restored and only the remaining ``max_epochs - epochs_done`` epochs run;
    with the same ``random_state`` the result equals an uninterrupted fit.

    Parameters
    ----------
    dirname : path-like
        Folder of the checkpoint (created if needed). Use one folder per
        training run: Stage 1 and Stage 2, or two subjects, need two.
    every : int, default=1
        Save after every ``every`` epochs (and at the end of training).
    resume : bool, default=True
        Restore an existing checkpoint at the start of ``fit``. If False, an
        existing checkpoint is overwritten.
    f_checkpoint : str, default="training_checkpoint.pt"
        File name inside ``dirname``.
    save_batches : bool, default=False
        Whether the file keeps the per-batch history entries of every epoch.
        By default only the last epoch's are kept: those of earlier epochs
        made the file grow by the number of batches with every epoch (a
        4.4 MB file at epoch 189 of a pooled BCI IV-2b fit, 83 KB without
        them), and no callback reads them after their epoch. A resumed fit
        then has ``batches`` empty for the epochs restored (their
        ``train_batch_count`` and epoch-level scores are kept); its weights
        and predictions are the same either way.

    Attributes
    ----------
    resumed_from_ : int
        Epochs restored from the checkpoint at the start of the last fit
        (0 when it started from scratch).
    resumed_time_ : float
        Seconds those restored epochs took when they ran (the sum of their
        ``dur`` in the history), so that a resumed fit can report its whole
        training time and not only the part after the restart.

    Notes
    -----
    Put it after the callbacks whose state it saves (it is, when given in an
    estimator's ``callbacks``: they come after the built-in ones). A run
    that finished (``max_epochs`` reached or early stopping) leaves a
    checkpoint marked finished: fitting again with ``resume=True`` restores
    the finished state and trains no further epoch; delete the folder or pass
    ``resume=False`` to train anew. A run stopped by Ctrl-C (which skorch
    ends quietly, like early stopping) is not marked finished and resumes
    from its last saved epoch. A checkpoint from another run (other
    data or network shapes) raises a ``ValueError``.
    """

    def __init__(
        self,
        dirname: str | os.PathLike = "checkpoints",
        *,
        every: int = 1,
        resume: bool = True,
        f_checkpoint: str = "training_checkpoint.pt",
        save_batches: bool = False,
    ):
        self.dirname = dirname
        self.every = every
        self.resume = resume
        self.f_checkpoint = f_checkpoint
        self.save_batches = save_batches

    @property
    def path(self) -> Path:
        """The checkpoint file."""
        return Path(self.dirname) / self.f_checkpoint

    # -- saving ------------------------------------------------------------------
    def _fingerprint(self, net, X) -> dict:
        shapes = [[k, list(v.shape)] for k, v in net.module_.state_dict().items()]
        return {"data": _data_fingerprint(X), "module": shapes}

    def _callback_states(self, net) -> dict:
        states = {}
        for name, cb in net.callbacks_:
            if cb is self:
                continue
            state = {}
            for key, value in vars(cb).items():
                if key.endswith("_") and not key.startswith("_"):
                    try:
                        state[key] = _plain(value)
                    except TypeError:
                        continue  # not part of the training state (e.g. an open file)
            states[name] = state
        return states

    def _history_rows(self, net) -> list:
        rows = list(net.history)
        if self.save_batches:
            return rows
        return [{**row, "batches": []} for row in rows[:-1]] + rows[-1:]

    def _save(self, net, finished: bool) -> None:
        cuda = (
            torch.cuda.get_rng_state_all()
            if torch.cuda.is_available() and torch.cuda.is_initialized()
            else []
        )
        np_state = np.random.get_state()  # noqa: NPY002 - the global state is what we save
        state = {
            "format": _FORMAT,
            "fingerprint": self._fingerprint_,
            "epochs_done": len(net.history),
            "finished": finished,
            "module": net.module_.state_dict(),
            "optimizer": net.optimizer_.state_dict(),
            "history": json.dumps(self._history_rows(net), default=_json_default),
            "callbacks": self._callback_states(net),
            "rng": {
                "torch": torch.get_rng_state(),
                "cuda": cuda,
                "numpy": [
                    np_state[0],
                    torch.from_numpy(np_state[1].astype(np.int64)),
                    *[_plain(v) for v in np_state[2:]],
                ],
                "python": _plain(random.getstate()),
            },
        }
        self.path.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.path.with_name(self.path.name + ".tmp")
        torch.save(state, tmp)
        os.replace(tmp, self.path)  # atomic: an interruption never leaves half a file

    # -- restoring ---------------------------------------------------------------
    def _restore(self, net, state: dict) -> None:
        from skorch.history import History

        net.module_.load_state_dict(state["module"])
        net.optimizer_.load_state_dict(state["optimizer"])
        net.history_ = History(json.loads(state["history"]))
        saved = state["callbacks"] if isinstance(state["callbacks"], dict) else {}
        for name, cb in net.callbacks_:
            if cb is self:
                continue  # its own state is never saved: the file does not set its paths
            fields = saved.get(name)
            for key, value in (fields if isinstance(fields, dict) else {}).items():
                if _is_state_field(cb, key):
                    setattr(cb, key, value)
        rng = state["rng"]
        torch.set_rng_state(rng["torch"])
        if rng["cuda"] and torch.cuda.is_available():
            torch.cuda.set_rng_state_all(rng["cuda"])
        kind, keys, *rest = rng["numpy"]
        np.random.set_state((kind, keys.numpy().astype(np.uint32), *rest))  # noqa: NPY002
        version, internal, gauss = rng["python"]
        random.setstate((version, tuple(internal), gauss))

    # -- skorch hooks --------------------------------------------------------------
    def on_train_begin(self, net, X=None, y=None, **kwargs):  # noqa: D102
        if int(self.every) < 1:
            raise ValueError(f"every must be a positive integer, got {self.every}.")
        self._fingerprint_ = self._fingerprint(net, X)
        self._max_epochs = net.max_epochs
        self.resumed_from_, self.resumed_time_ = 0, 0.0
        if not (self.resume and self.path.is_file()):
            return
        try:
            state = torch.load(self.path, weights_only=True, map_location="cpu")
        except Exception as err:
            raise ValueError(
                f"Could not read the checkpoint {self.path} ({err}); delete it or pass "
                "resume=False."
            ) from err
        if state.get("format") != _FORMAT or state.get("fingerprint") != self._fingerprint_:
            raise ValueError(
                f"The checkpoint {self.path} belongs to another training run (other data or "
                "network shapes); use another dirname, delete it, or pass resume=False."
            )
        self._restore(net, state)
        done = int(state["epochs_done"])
        self.resumed_from_ = done
        self.resumed_time_ = float(sum(row.get("dur", 0.0) for row in net.history[:done]))
        # fit_loop reads max_epochs after on_train_begin: run only what is left.
        net.max_epochs = 0 if state["finished"] else max(int(self._max_epochs) - done, 0)

    def on_epoch_end(self, net, **kwargs):  # noqa: D102
        if len(net.history) % int(self.every) == 0:
            self._save(net, finished=False)

    def _finished(self, net) -> bool:
        # An epoch interrupted by Ctrl-C leaves a history row without its duration.
        done = sum("dur" in row for row in net.history)
        if done >= int(self._max_epochs):
            return True
        # Early stopping ends a run too; skorch signals both it and Ctrl-C with a
        # KeyboardInterrupt, so ask the callbacks whether their patience ran out.
        for _, cb in net.callbacks_:
            patience, misses = getattr(cb, "patience", None), getattr(cb, "misses_", None)
            if patience is not None and misses is not None and misses >= patience:
                return True
        return False

    def on_train_end(self, net, **kwargs):  # noqa: D102
        net.max_epochs = self._max_epochs
        if self._finished(net):
            self._save(net, finished=True)
        # Otherwise (Ctrl-C) the last epoch's checkpoint is the state to resume from.
