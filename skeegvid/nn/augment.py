"""Augmentation of training windows with braindecode's transforms.

braindecode's :class:`~braindecode.augmentation.AugmentedDataLoader` applies a
:class:`~braindecode.augmentation.Compose` of transforms to each training batch
in its collate step. A skeegvid batch is a
:class:`~skeegvid.nn.data.ContextBatch`: the transforms apply to its
``windows``, each window once, so a window keeps one augmented version in every
context (history, current window, Stage 1 target) that uses it. The contexts'
indices and the labels are left as they are; transforms that mix labels
(:class:`~braindecode.augmentation.Mixup`) are refused.

Two ways to hook it in, with the same effect:

- :class:`AugmentedCollator` wraps the training collate function, as
  ``AugmentedDataLoader`` does (``iterator_train__collate_fn``; the validation
  iterator keeps the plain one);
- :class:`AugmentBatches`, a skorch callback for an estimator's ``callbacks``,
  augments each training batch when it begins (never validation batches).

braindecode is imported when a transform is checked, not with this module.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import torch
from skorch.callbacks import Callback

from .data import ContextBatch

__all__ = ["AugmentBatches", "AugmentedCollator", "augment_batch", "compose_transforms"]


def compose_transforms(transforms) -> Callable[[torch.Tensor], torch.Tensor]:
    """One callable ``windows -> windows`` from braindecode transforms.

    Parameters
    ----------
    transforms : Transform or sequence of Transform or (name, kwargs) pairs
        ``braindecode.augmentation`` transforms, applied in order (as
        :class:`~braindecode.augmentation.Compose` does). Each has its own
        ``probability`` and ``random_state``. A pair such as
        ``("FTSurrogate", {"probability": 0.5})`` names a transform class of
        ``braindecode.augmentation`` and its arguments: unlike an instance (a
        torch module), it can be kept in skeegvid's safe save format.

    Returns
    -------
    callable
        Maps a tensor ``(n_windows, n_chans, n_times)`` to one of the same shape.

    Raises
    ------
    TypeError
        If an item is not a braindecode ``Transform``.
    ValueError
        If the list is empty or a transform mixes labels (``Mixup``).
    """
    import braindecode.augmentation as augmentation
    from braindecode.augmentation import Compose, Mixup, Transform

    items = [transforms] if isinstance(transforms, Transform) else list(transforms or [])
    if not items:
        raise ValueError("transforms is empty: give at least one braindecode transform.")
    items = [_build(item, augmentation) for item in items]
    for item in items:
        if not isinstance(item, Transform):
            raise TypeError(
                "transforms must be braindecode.augmentation.Transform objects, got "
                f"{type(item).__name__}."
            )
        if isinstance(item, Mixup):
            raise ValueError(
                "Mixup mixes the labels, but the labels of context batches are per context, "
                "not per window: it cannot be applied here."
            )
    compose = Compose(items)

    def apply(windows: torch.Tensor) -> torch.Tensor:
        # Compose passes (X, y) through every transform; these labels are not used
        dummy = torch.zeros(len(windows), device=windows.device)
        out, _ = compose(windows, dummy)
        return out.to(windows.dtype)

    return apply


def _build(item, augmentation):
    """A transform from an instance (returned as is) or a ``(name, kwargs)`` pair."""
    if isinstance(item, (tuple, list)) and len(item) == 2 and isinstance(item[0], str):
        name, kwargs = item
        cls = getattr(augmentation, name, None)
        if not (isinstance(cls, type) and issubclass(cls, augmentation.Transform)):
            raise ValueError(f"braindecode.augmentation has no transform {name!r}.")
        return cls(**dict(kwargs or {}))
    return item


def augment_batch(batch: ContextBatch, transform: Callable) -> ContextBatch:
    """A copy of ``batch`` whose windows went through ``transform``.

    Parameters
    ----------
    batch : ContextBatch
    transform : callable
        ``windows -> windows`` (e.g. from :func:`compose_transforms`).

    Returns
    -------
    ContextBatch
        New windows; the same index tensors. ``batch`` is not modified.
    """
    windows = transform(batch.windows)
    if windows.shape != batch.windows.shape:
        raise ValueError(
            f"The transform changed the windows' shape from {tuple(batch.windows.shape)} to "
            f"{tuple(windows.shape)}; only shape-preserving transforms can be used."
        )
    return ContextBatch(windows, batch.history, batch.current, batch.target, batch.event)


class AugmentedCollator:
    """A training collate function followed by augmentation, like ``AugmentedDataLoader``.

    Parameters
    ----------
    collate : callable
        The plain collate function (an :class:`~skeegvid.nn.data.EventCollator`),
        returning ``(ContextBatch, labels)``.
    transforms : Transform or sequence of Transform or (name, kwargs) pairs
        braindecode transforms (see :func:`compose_transforms`).

    Notes
    -----
    Give it as ``iterator_train__collate_fn`` only: validation and prediction
    batches must stay unaugmented.
    """

    def __init__(self, collate: Callable, transforms: Sequence):
        self.collate = collate
        self.transforms = transforms
        self._apply = compose_transforms(transforms)

    def __call__(self, items) -> tuple[ContextBatch, torch.Tensor]:
        batch, labels = self.collate(items)
        return augment_batch(batch, self._apply), labels

    def __repr__(self) -> str:
        return f"AugmentedCollator({self.collate!r}, transforms={self.transforms!r})"


class AugmentBatches(Callback):
    """skorch callback: augment the windows of every training batch.

    Parameters
    ----------
    transforms : Transform or sequence of Transform or (name, kwargs) pairs
        braindecode transforms (see :func:`compose_transforms`).

    Notes
    -----
    skorch hands ``on_batch_begin`` the very batch that the training step then
    uses, so replacing its ``windows`` here augments what the network sees.
    Validation batches (``training=False``) are left alone.
    """

    def __init__(self, transforms):
        self.transforms = transforms

    def initialize(self) -> AugmentBatches:
        """Check the transforms and compose them (fails early on a bad list)."""
        self.apply_ = compose_transforms(self.transforms)
        return self

    def on_batch_begin(self, net, batch=None, training=None, **kwargs) -> None:
        """Replace the training batch's windows by their augmented version.

        Parameters
        ----------
        net : skorch.NeuralNet
            The network being trained (unused).
        batch : tuple
            ``(ContextBatch, labels)``.
        training : bool
            Whether the batch is a training batch.
        **kwargs
            skorch's callback arguments (unused).
        """
        if not training:
            return
        X = batch[0]
        X.windows = augment_batch(X, self.apply_).windows
