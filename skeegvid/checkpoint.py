"""Moved: :class:`TrainingCheckpoint` lives in :mod:`skeegvid.callbacks`."""

from .callbacks import TrainingCheckpoint

__all__ = ["TrainingCheckpoint"]
