"""Linear probe: how much class information Stage 1 puts into EEGNet's embeddings.

A logistic regression is fitted on the embeddings of three Stage 1 stacks of
the same EEGNet (``TLPPretrainer("EEGNetv4")``, latent 32) and scored on a
held-out recording day:

* ``untrained`` -- the stack at its random initialisation (one epoch at
  ``lr=0``: no weight moves, only the BatchNorm statistics follow the data);
  the floor every pretraining must beat, and usually far above chance;
* ``latent only`` -- Stage 1 without labels (``lambda_cls=0``): EMA-target
  latent prediction of the next 1-s window alone;
* ``TLP`` -- Stage 1 as in the study (``lambda_cls=0.1``, weak label guidance).

Data: the built-in VIG-48 simulator on a 2 x 4 grid (8 classes, chance
12.5 %), signal strength 1, 96 cues of 3-6 s a day; the probes are trained on
days 0-1 and tested on day 2 (a cross-day split: the day's gains, offsets,
saccade timing and gaze calibration change). The table gives window-level
(each 1-s window embedded on its own history) and trial-level (the mean
embedding of a cue) accuracy per seed, then the paired differences (seed =
network initialisation, validation split and shuffling; the data are fixed).
With ~400 test windows and ~100 test cues, one number carries a sampling error
of about 2 pts (window) and 4 pts (trial).

Both Stage 1 runs train all their epochs (``patience=None``): with early
stopping the best-validation-loss epoch is restored, and Stage 1's validation
loss is not a measure of what the probe needs.

Measured at the default size (seeds 0-1, 20 Stage 1 epochs; about 2 min on 2
CPU cores with 1 torch thread), mean window / trial accuracy: untrained 65.4 /
72.9 %, latent only 71.9 / 79.2 %, TLP 78.1 / 80.2 %. TLP beat the untrained
stack in both seeds (+12.7 pts of window accuracy), latent-only prediction
did too (+6.5 pts): on this data Stage 1 makes the embeddings more linearly
decodable, and the weak label guidance does about half of it.

Sizes (flag ``--size`` or the environment variable ``SKEEGVID_EXAMPLE_SIZE``):
``tiny`` (a smoke test, ~20 s, numbers meaningless), ``default``, ``large``
(192 cues a day, 4 days, 100 Stage 1 epochs, seeds 0-4; not measured on CPU,
meant for ``--device cuda``).

    python examples/linear_probe.py [--size tiny|default|large] [--threads 1] [--device cpu]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

SIZES = {
    "tiny": dict(n_days=3, n_trials_per_day=24, max_epochs=2, seeds=(0,)),
    "default": dict(n_days=3, n_trials_per_day=96, max_epochs=20, seeds=(0, 1)),
    "large": dict(n_days=4, n_trials_per_day=192, max_epochs=100, seeds=(0, 1, 2, 3, 4)),
}
GRID = (2, 4)
SIGNAL_STRENGTH = 1.0
LATENT_DIM = 32
ARMS = {  # name -> TLPPretrainer parameters (on top of the common ones)
    "untrained": dict(lr=0.0, max_epochs=1),
    "latent only": dict(lambda_cls=0.0, lr=1e-3),
    "TLP": dict(lambda_cls=0.1, lr=1e-3),
}


def parse_args(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--size",
        default=os.environ.get("SKEEGVID_EXAMPLE_SIZE", "default"),
        help="tiny, default or large (default: $SKEEGVID_EXAMPLE_SIZE or 'default')",
    )
    parser.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    parser.add_argument("--device", default="cpu", help="torch device (default cpu)")
    args = parser.parse_args(argv)
    if args.size not in SIZES:
        parser.error(f"--size must be one of {sorted(SIZES)}, got {args.size!r}")
    return args


def probe_scores(Z_train, y_train, Z_test, y_test):
    """Fit a standardised logistic regression on embeddings; return test accuracy."""
    from sklearn.linear_model import LogisticRegression
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    probe = make_pipeline(StandardScaler(), LogisticRegression(C=0.1, max_iter=2000))
    return probe.fit(Z_train, y_train).score(Z_test, y_test)


def main(argv=None):
    args = parse_args(argv)
    size = SIZES[args.size]
    start = time.perf_counter()
    import torch

    torch.set_num_threads(args.threads)
    from skeegvid import EEGNetv4, TLPPretrainer, make_preprocessing
    from skeegvid.datasets import simulate_vig48

    sim = simulate_vig48(
        n_days=size["n_days"],
        n_trials_per_day=size["n_trials_per_day"],
        grid_shape=GRID,
        signal_strength=SIGNAL_STRENGTH,
        random_state=0,
    )
    test_day = sim.day.max()
    train = sim.day != test_day
    X_train = [x for x, keep in zip(sim.X, train, strict=True) if keep]
    X_test = [x for x, keep in zip(sim.X, train, strict=True) if not keep]
    y_train, y_test = sim.y[train], sim.y[~train]
    # The study's preprocessing, fitted on the training days only.
    prep = make_preprocessing(sim.sfreq).fit(X_train, y_train)
    X_train, X_test = prep.transform(X_train), prep.transform(X_test)
    n_classes = GRID[0] * GRID[1]
    chance = 1 / n_classes
    print(
        f"VIG-48 simulator, {GRID[0]} x {GRID[1]} grid ({n_classes} classes), strength "
        f"{SIGNAL_STRENGTH}: train days 0-{test_day - 1} ({len(y_train)} cues), test day "
        f"{test_day} ({len(y_test)} cues); size {args.size!r}"
    )
    print(f"chance: {chance:.1%} (window and trial level)")
    print()
    header = f"{'Stage 1 stack':<13} {'seed':>4} {'window':>8} {'trial':>8} {'epochs':>6}"
    print(header)
    print("-" * len(header))

    results = {arm: [] for arm in ARMS}
    for seed in size["seeds"]:
        for arm, params in ARMS.items():
            pre = TLPPretrainer(
                EEGNetv4,
                sfreq=sim.sfreq,
                latent_dim=LATENT_DIM,
                max_epochs=params.get("max_epochs", size["max_epochs"]),
                patience=None,
                device=args.device,
                random_state=seed,
                verbose=0,
                **{k: v for k, v in params.items() if k != "max_epochs"},
            ).fit(X_train, y_train)
            # Trial level: one embedding per cue (the mean over its windows).
            trial = probe_scores(pre.transform(X_train), y_train, pre.transform(X_test), y_test)
            # Window level: one embedding per 1-s window, labelled with its cue.
            window = probe_scores(
                pre.transform_windows(X_train),
                y_train[pre.window_trial_index(X_train)],
                pre.transform_windows(X_test),
                y_test[pre.window_trial_index(X_test)],
            )
            results[arm].append((window, trial))
            print(
                f"{arm:<13} {seed:>4} {window:>8.1%} {trial:>8.1%} {len(pre.history_):>6}",
                flush=True,
            )

    print()
    print(f"{'mean':<13} {'':>4} {'window':>8} {'trial':>8}")
    for arm, rows in results.items():
        mean = np.mean(rows, axis=0)
        print(f"{arm:<13} {'':>4} {mean[0]:>8.1%} {mean[1]:>8.1%}")
    print()
    n = len(size["seeds"])
    for a, b in [("TLP", "untrained"), ("latent only", "untrained"), ("TLP", "latent only")]:
        diff = np.asarray(results[a]) - np.asarray(results[b])
        wins = int(np.sum(diff[:, 0] > 0))
        print(
            f"{a} - {b}: window {100 * diff[:, 0].mean():+.1f} pts, trial "
            f"{100 * diff[:, 1].mean():+.1f} pts (window higher in {wins} of {n} seeds)"
        )
    window_mean = {arm: np.mean(rows, axis=0)[0] for arm, rows in results.items()}
    print(
        f"Reading: random EEGNet features already sit "
        f"{100 * (window_mean['untrained'] - chance):.0f} pts above chance (the planted gaze "
        "steps are linearly visible); at window level Stage 1 moves the probe by "
        f"{100 * (window_mean['latent only'] - window_mean['untrained']):+.1f} pts without "
        f"labels and by {100 * (window_mean['TLP'] - window_mean['untrained']):+.1f} pts with "
        "weak label guidance (TLP)."
    )
    print(f"total time: {time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
