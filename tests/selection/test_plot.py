"""Tests of the selection figure, :mod:`skeegvid.selection.plot` (SPEC §8)."""

from __future__ import annotations

import numpy as np
import pytest

from skeegvid.datasets.scenes import simulate_scene

N_CELLS = 48


def test_plot_selection_returns_figure_and_saves_png(tmp_path, monkeypatch):
    import matplotlib
    from matplotlib.figure import Figure

    from skeegvid.selection.plot import plot_selection

    def no_switch(*args, **kwargs):
        raise AssertionError("plot_selection must not switch the matplotlib backend")

    monkeypatch.setattr(matplotlib, "use", no_switch)
    scene = simulate_scene(n_objects=4, random_state=0)
    posterior = np.random.default_rng(0).dirichlet(np.ones(N_CELLS))
    fig = plot_selection(scene.image, posterior, scene.cells, chosen=2, true=1, masks=scene.masks)
    assert isinstance(fig, Figure)
    path = tmp_path / "selection.png"
    fig.savefig(path, dpi=60)
    assert path.stat().st_size > 1000 and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(ValueError, match="48 cells"):
        plot_selection(scene.image, posterior[:10], scene.cells, 0)
