"""Classical anchors (TS+LR, CSP+LDA): moved to :mod:`skeegvid.evaluation.baselines`.

This module re-exports its public names so that old imports keep working.
"""

from __future__ import annotations

from .evaluation.baselines import WindowedClassifier, make_csp_lda, make_ts_lr

__all__ = ["WindowedClassifier", "make_csp_lda", "make_ts_lr"]
