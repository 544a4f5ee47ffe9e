"""The main job: EEG-VID with and without Stage 1 on the simulated VIG-48 task.

Everything runs offline on built-in simulated data: recording days
``0 .. n_days - 2`` train the decoders, the last day tests them (a cross-day
split, harder than within-day). The demo prints window-level Top-1/Top-5
and trial accuracy next to chance, then the candidate-constrained 4-object
selection accuracy (method §8) on simulated tabletop scenes, and writes a
JSON of the numbers and two figures.

It prints one progress line per epoch (elapsed time and an estimate of the
time left), runs torch on ``threads`` threads (1 by default: reproducible
numbers and no oversubscription of a busy machine) and, with
:meth:`DemoConfig.smoke_test`, shrinks to under a minute on 2 CPU cores while
still running every step.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["SMOKE", "DemoConfig", "format_table", "readme_table", "run_demo"]

#: What :meth:`DemoConfig.smoke_test` changes: fewer days, trials and epochs.
SMOKE: dict = dict(n_days=2, n_trials_per_day=48, max_epochs=4, patience=4)


@dataclass
class DemoConfig:
    """Size and training budget of the demo (defaults: about 2.5 min of CPU time).

    ``threads`` is the number of torch threads during the demo (restored
    afterwards); ``None`` keeps torch's setting. ``verbose``: 0 prints
    nothing, 1 progress lines, 2 also skorch's epoch tables.
    """

    n_days: int = 3
    n_trials_per_day: int = 96
    signal_strength: float = 1.5
    max_epochs: int = 40
    patience: int = 10
    latent_dim: int = 64
    encoder: dict = field(default_factory=lambda: dict(emb_dim=32, n_layers=1, pool=8))
    n_objects: int = 4
    # The study's 3e-4 / 1e-4, scaled up for a short CPU budget, keeping the
    # study's ratio of Stage 1 to Stage 2 learning rate.
    lr_stage1: float = 1e-3
    lr_stage2: float = 3e-4
    seed: int = 0
    device: str = "cpu"
    threads: int | None = 1
    out: str = "skeegvid-demo"
    verbose: int = 1
    smoke: bool = False

    @classmethod
    def smoke_test(cls, **overrides) -> DemoConfig:
        """The demo at smoke size (:data:`SMOKE`): every step, under a minute on 2 cores.

        Parameters
        ----------
        **overrides
            Fields to set on top of the smoke settings.

        Returns
        -------
        DemoConfig
        """
        return cls(**{**SMOKE, "smoke": True, **overrides})


def _log(message: str, verbose: int) -> None:
    if verbose:
        print(message, flush=True)


def _split_days(sim):
    day = np.asarray(sim.day)
    test_day = day.max()
    train = np.flatnonzero(day != test_day)
    test = np.flatnonzero(day == test_day)
    take = (
        (lambda X, idx: [X[i] for i in idx]) if isinstance(sim.X, list) else (lambda X, idx: X[idx])
    )
    return (take(sim.X, train), sim.y[train]), (take(sim.X, test), sim.y[test]), int(test_day)


def _progress(cfg: DemoConfig, name: str, keys) -> list:
    """The progress callback of one stage, or none when quiet."""
    if not cfg.verbose:
        return []
    from .progress import EpochProgress

    return [EpochProgress(name, keys=keys)]


def _make_pipeline(cfg: DemoConfig, sfreq: float, grid_shape, name: str, pretrain: bool):
    from .classifier import EEGVIDClassifier
    from .pipeline import WindowPipeline
    from .preprocessing import make_preprocessing
    from .pretrain import TLPPretrainer

    common = dict(
        sfreq=sfreq,
        latent_dim=cfg.latent_dim,
        max_epochs=cfg.max_epochs,
        patience=cfg.patience,
        device=cfg.device,
        random_state=cfg.seed,
        verbose=max(cfg.verbose - 1, 0),
        module_kwargs=cfg.encoder,
    )
    stage1 = (
        TLPPretrainer(
            "eegvid",
            lr=cfg.lr_stage1,
            callbacks=_progress(
                cfg, f"[{name}] Stage 1", ("train_loss", "valid_loss", "valid_selection")
            ),
            **common,
        )
        if pretrain
        else False
    )
    clf = EEGVIDClassifier(
        "eegvid",
        pretrain=stage1,
        grid_shape=grid_shape,
        lr=cfg.lr_stage2,
        callbacks=_progress(cfg, f"[{name}] Stage 2", ("train_loss", "valid_loss", "valid_acc")),
        **common,
    )
    return WindowPipeline([("preprocessing", make_preprocessing(sfreq)), ("eegvid", clf)])


def _selection(cfg: DemoConfig, decoder, X_test, y_test, grid_shape):
    """Candidate-constrained selection on simulated scenes, one per test trial."""
    from .datasets.scenes import simulate_scene
    from .selection import CandidateSelector, masks_to_cells
    from .selection.segmenters import ClassicalSegmenter

    rng = np.random.default_rng(cfg.seed + 1)
    n_cells = grid_shape[0] * grid_shape[1]
    segmenter = ClassicalSegmenter()
    candidates, truth, scenes = [], [], []
    for target in y_test:
        others = rng.choice(
            np.setdiff1d(np.arange(n_cells), [target]), cfg.n_objects - 1, replace=False
        )
        cells = np.concatenate([[target], others])
        rng.shuffle(cells)
        scene = simulate_scene(
            n_objects=cfg.n_objects,
            grid_shape=grid_shape,
            cells=cells,
            random_state=int(rng.integers(2**31)),
        )
        found = masks_to_cells(segmenter.segment(scene.image), grid_shape)
        candidates.append(found)
        truth.append(int(np.flatnonzero(found == target)[0]) if target in found else -1)
        scenes.append(scene)
    truth = np.asarray(truth)
    selector = CandidateSelector(decoder=decoder, grid_shape=grid_shape).fit(X_test)
    ok = truth >= 0
    kept_X = [X_test[i] for i in np.flatnonzero(ok)] if isinstance(X_test, list) else X_test[ok]
    kept_c = [candidates[i] for i in np.flatnonzero(ok)]
    result = {
        "n_scenes": int(len(truth)),
        "segmentation_recall": float(ok.mean()),
        "trial_selection_accuracy": float(selector.score(kept_X, truth[ok], kept_c)),
        "window_selection_accuracy": float(selector.score_windows(kept_X, truth[ok], kept_c)),
        "chance": float(selector.chance_level(kept_c)),
    }
    return result, scenes, candidates


def _figures(out: Path, fitted: dict, X_test, y_test, grid_shape, scene, cands):
    from matplotlib.figure import Figure
    from matplotlib.ticker import PercentFormatter

    from .plotting import plot_grid_posterior, plot_history
    from .selection.plot import plot_selection

    n_cells = grid_shape[0] * grid_shape[1]
    fig = Figure(figsize=(12, 8.5), layout="constrained")
    axes = fig.subplots(2, 2).ravel()
    # Every curve panel marks the epoch each fit restored: Stage 1 chooses it by
    # its validation selection score (not the raw loss), Stage 2 by its valid loss.
    pretrainer = fitted["EEG-VID"][-1].pretrainer_
    plot_history(
        {"Stage 1": pretrainer.history_},
        keys=("train_selection", "valid_selection"),
        ax=axes[0],
        ylabel="selection score (lower is better)",
        selected={"Stage 1": pretrainer.selected_epoch_},
    )
    axes[0].set_title("EEG-VID Stage 1: the score that selects the epoch")
    stage2 = {name: pipe[-1].history_ for name, pipe in fitted.items()}
    restored = {name: pipe[-1].selected_epoch_ for name, pipe in fitted.items()}
    plot_history(
        stage2,
        keys=("train_ce", "valid_ce"),
        ax=axes[1],
        chance=float(np.log(n_cells)),
        chance_label=f"chance: ln {n_cells} = {np.log(n_cells):.2f}",
        ylabel="cross-entropy",
        selected=restored,
    )
    axes[1].set_title("Stage 2 cross-entropy (lower is better)")
    plot_history(
        stage2,
        keys=("valid_acc",),
        ax=axes[2],
        chance=1 / n_cells,
        chance_label=f"chance: 1/{n_cells} = {100 / n_cells:.1f} %",
        ylabel="window accuracy",
        selected=restored,
    )
    axes[2].set_title("Stage 2 validation accuracy (1-s windows)")
    axes[2].yaxis.set_major_formatter(PercentFormatter(1.0))
    axes[2].set_ylim(bottom=0)
    pipe = fitted["EEG-VID"]
    posterior = pipe.predict_proba(X_test[:1])[0]
    plot_grid_posterior(
        posterior,
        grid_shape,
        true=int(y_test[0]),
        ax=axes[3],
        title="EEG-VID posterior, test trial 0",
    )
    fig.savefig(out / "demo.png", dpi=110)
    chosen = int(np.argmax([posterior[c] for c in cands]))
    true = np.flatnonzero(np.asarray(cands) == int(y_test[0]))
    fig = plot_selection(
        scene.image, posterior, cands, chosen, grid_shape, true=int(true[0]) if len(true) else None
    )
    fig.savefig(out / "selection.png", dpi=110, bbox_inches="tight")


def run_demo(cfg: DemoConfig | None = None) -> dict:
    """Run the demo and return (and write) its numbers.

    Parameters
    ----------
    cfg : DemoConfig, optional
        Defaults to ``DemoConfig()``; ``DemoConfig.smoke_test()`` for the
        smoke size.

    Returns
    -------
    dict
        The numbers written to ``<out>/results.json``.
    """
    from ._runtime import TorchThreads

    cfg = cfg or DemoConfig()
    with TorchThreads(cfg.threads) as threads:
        n = threads.n_threads_
        if cfg.threads is None:
            note = (
                f"Using torch's current setting of {n} thread{'s' * (n != 1)}; more threads than "
                "free cores slow a busy machine down, and the numbers depend on the setting "
                "(--threads 1, the default, reproduces the README)."
            )
        elif n == 1:
            note = (
                "Using 1 torch thread (the default: reproducible numbers, no oversubscription); "
                "change with --threads N (DemoConfig.threads)."
            )
        else:
            note = f"Using {n} torch threads (--threads N, DemoConfig.threads; the default is 1)."
        _log(note, cfg.verbose)
        return _run(cfg, threads.n_threads_)


def _run(cfg: DemoConfig, n_threads: int) -> dict:
    from .datasets import simulate_vig48

    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()
    if cfg.smoke:
        _log(
            "Smoke size: a check that every step runs, not a measurement "
            "(drop --smoke for the README's numbers).",
            cfg.verbose,
        )
    sim = simulate_vig48(
        n_days=cfg.n_days,
        n_trials_per_day=cfg.n_trials_per_day,
        signal_strength=cfg.signal_strength,
        random_state=cfg.seed,
    )
    grid_shape = tuple(sim.grid_shape)
    n_cells = grid_shape[0] * grid_shape[1]
    (X_tr, y_tr), (X_te, y_te), test_day = _split_days(sim)
    _log(
        f"Simulated VIG-48: {len(sim.y)} cues of 3-6 s, {len(sim.ch_names)} channels "
        f"{list(sim.ch_names)} at {sim.sfreq:g} Hz, {cfg.n_days} days; "
        f"train on days 0-{test_day - 1} ({len(y_tr)} cues), "
        f"test on day {test_day} ({len(y_te)} cues).",
        cfg.verbose,
    )
    from ._provenance import provenance

    results: dict = {
        "config": asdict(cfg),
        "torch_threads": n_threads,
        "provenance": provenance(n_threads),
        "models": {},
    }
    fitted = {}
    for name, pretrain in [("EEG-VID w/o Stage 1", False), ("EEG-VID", True)]:
        t0 = time.perf_counter()
        _log(
            f"[{name}] training ({'Stage 1 + Stage 2' if pretrain else 'Stage 2 only'}) ...",
            cfg.verbose,
        )
        pipe = _make_pipeline(cfg, sim.sfreq, grid_shape, name, pretrain).fit(X_tr, y_tr)
        clf = pipe[-1]
        metrics = {
            "top1_window": pipe.top_k_score(X_te, y_te, k=1, level="window"),
            "top5_window": pipe.top_k_score(X_te, y_te, k=5, level="window"),
            "top1_trial": pipe.top_k_score(X_te, y_te, k=1, level="trial"),
            "top5_trial": pipe.top_k_score(X_te, y_te, k=5, level="trial"),
            "fit_seconds": time.perf_counter() - t0,
            "stage1_epochs": len(clf.pretrainer_.history_) if clf.pretrainer_ is not None else 0,
            "stage2_epochs": len(clf.history_),
            "stage1_selected_epoch": (
                clf.pretrainer_.selected_epoch_ if clf.pretrainer_ is not None else None
            ),
            "stage2_selected_epoch": clf.selected_epoch_,
        }
        _log(f"[{name}] done in {metrics['fit_seconds']:.0f} s", cfg.verbose)
        results["models"][name] = metrics
        fitted[name] = pipe
    results["chance"] = {"top1": 1 / n_cells, "top5": 5 / n_cells}

    _log("Candidate selection on simulated scenes and figures ...", cfg.verbose)
    decoder = fitted["EEG-VID"]
    X_te_t = decoder[:-1].transform(X_te)
    selection, scenes, cands = _selection(cfg, decoder[-1], X_te_t, y_te, grid_shape)
    results["selection"] = selection
    _figures(out, fitted, X_te, y_te, grid_shape, scenes[0], cands[0])
    results["seconds"] = time.perf_counter() - t_start
    (out / "results.json").write_text(json.dumps(results, indent=2, default=float))
    if cfg.verbose:
        print(format_table(results))
        print(
            f"Wrote {out / 'results.json'}, {out / 'demo.png'} and {out / 'selection.png'} "
            f"in {results['seconds']:.0f} s.",
            flush=True,
        )
    return results


def _table_rows(results: dict) -> list[str]:
    """One Markdown row per model and one for chance, in percent."""
    c = results["chance"]
    rows = [
        (name, m["top1_window"], m["top5_window"], m["top1_trial"], m["top5_trial"])
        for name, m in results["models"].items()
    ]
    rows.append(("chance", c["top1"], c["top5"], c["top1"], c["top5"]))
    return [
        "| " + " | ".join([name, *(f"{100 * v:.2f} %" for v in vals)]) + " |"
        for name, *vals in rows
    ]


def format_table(results: dict) -> str:
    """The demo's results as a Markdown table."""
    lines = [
        "",
        "| model (cross-day test) | Top-1 window | Top-5 window | Top-1 trial | Top-5 trial |",
        "|---|---|---|---|---|",
        *_table_rows(results),
    ]
    sel = results.get("selection")
    if sel:
        lines += [
            "",
            f"Candidate-constrained selection ({sel['n_scenes']} scenes, "
            f"segmenter found the target in {100 * sel['segmentation_recall']:.0f} %): "
            f"window {100 * sel['window_selection_accuracy']:.2f} %, "
            f"trial {100 * sel['trial_selection_accuracy']:.2f} %, "
            f"chance {100 * sel['chance']:.2f} %.",
        ]
    return "\n".join(lines)


def readme_table(results: dict) -> str:
    """The README's demo section body, rendered from a ``results.json``.

    ``benchmarks/demo_table.py`` writes it between the README's
    ``<!-- demo-table -->`` markers from ``benchmarks/results/demo.json``, and a
    test checks that the two agree.

    Parameters
    ----------
    results : dict
        What :func:`run_demo` returned (or wrote to ``results.json``).

    Returns
    -------
    str
        A Markdown table and one line on the candidate selection.
    """
    sel = results["selection"]
    lines = [
        "| model | Top-1 | Top-5 | Top-1 trial | Top-5 trial |",
        "|---|---|---|---|---|",
        *_table_rows(results),
        "",
        f"4-object candidate selection with EEG-VID: "
        f"{100 * sel['window_selection_accuracy']:.1f} % of windows "
        f"({100 * sel['trial_selection_accuracy']:.1f} % of trials) against "
        f"{100 * sel['chance']:.0f} % chance.",
    ]
    return "\n".join(lines)
