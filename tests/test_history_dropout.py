"""``history_dropout``: Stage 2's training contexts sometimes see their window alone."""

import numpy as np
import pytest
import torch
from _data import planted_trials

from skeegvid import EEGVIDClassifier
from skeegvid.nn.data import EventCollator

FAST = dict(window_size=64, latent_dim=16, batch_size=32, verbose=0, random_state=0,
            pretrain=False, module_kwargs=dict(emb_dim=16, n_layers=1, n_heads=2))  # fmt: skip


def _events(n_events=6, n_windows=4):
    return [(torch.randn(n_windows, 3, 8), label % 2) for label in range(n_events)]


def test_collator_replaces_histories_by_the_current_window():
    items = _events()
    full, _ = EventCollator(4, include_last=True)(items)
    alone, _ = EventCollator(4, include_last=True, history_dropout=1.0 - 1e-9)(items)
    np.testing.assert_array_equal(alone.history, full.current[:, None].expand(-1, 4))
    torch.manual_seed(0)
    half, _ = EventCollator(4, include_last=True, history_dropout=0.5)(items)
    replaced = (half.history == half.current[:, None]).all(1)
    kept = (half.history == full.history).all(1)
    assert (replaced | kept).all()  # a history is whole or its window alone
    # a first window's history is its window alone anyway; some later ones changed
    assert 0 < (replaced & ~(full.history == full.current[:, None]).all(1)).sum() < len(replaced)
    torch.manual_seed(0)
    again, _ = EventCollator(4, include_last=True, history_dropout=0.5)(items)
    np.testing.assert_array_equal(again.history, half.history)  # torch's generator draws it


def test_it_changes_the_fit_and_is_reproducible():
    X, y = planted_trials(n_trials=32, seed=0)
    base = EEGVIDClassifier(max_epochs=2, **FAST).fit(X, y).predict_proba(X)
    p1 = EEGVIDClassifier(max_epochs=2, history_dropout=0.5, **FAST).fit(X, y).predict_proba(X)
    p2 = EEGVIDClassifier(max_epochs=2, history_dropout=0.5, **FAST).fit(X, y).predict_proba(X)
    np.testing.assert_array_equal(p1, p2)
    assert not np.allclose(p1, base)


@pytest.mark.parametrize("value", [-0.1, 1.0, 2])
def test_out_of_range_is_refused_before_training(value):
    X, y = planted_trials(n_trials=16, seed=0)
    with pytest.raises(ValueError, match="history_dropout must be in"):
        EEGVIDClassifier(max_epochs=1, history_dropout=value, **FAST).fit(X, y)
