"""skeegvid inside MOABB: a cross-session evaluation on a planted-signal dataset, offline.

MOABB's ``CrossSessionEvaluation`` (train on one recording day, test on the
other, per subject) runs four pipelines on
``skeegvid.datasets.SimulatedVIG48Dataset``, the VIG-48 simulator served as a
MOABB dataset (nothing is downloaded; unlike MOABB's ``FakeDataset`` it has a
signal to find): 2 subjects, 2 days of 96 cues of 4 s, a 2 x 4 grid (8
classes, chance 12.5 %; MOABB scores multi-class problems by accuracy),
signal strength 1.

* ``TS+LR 8-30Hz`` -- the classical motor-imagery anchor
  (``skeegvid.baselines.make_ts_lr``: 8-30 Hz band-pass, covariances, tangent
  space, logistic regression). The planted gaze signal is a slow EOG step
  whose SIGN encodes the column, and covariances drop signs: what it gets
  comes from power, e.g. the alpha lateralisation (a reminder that a
  classical pipeline has to fit the signal; with more data, ``--size large``,
  it gets more of it).
* ``window-shape+LR`` -- a classical pipeline that does fit it: skeegvid's
  preprocessing, then each channel's mean 1-s window shape (16 bins), a
  standard scaler and a logistic regression.
* ``EEGNet`` and ``TLP-EEGNet`` -- ``EEGVIDClassifier("EEGNetv4")`` without
  and with Stage 1 (``TLPPretrainer``, 15 epochs at lr 1e-3, no early
  stopping), then the same 20 epochs of Stage 2 at lr 1e-3.

MOABB hands skeegvid arrays in microvolts; skeegvid's preprocessing and the
estimators' input scaling make the unit irrelevant. MOABB's results file goes
to a temporary folder (``hdf5_path``), and ``MNE_DATA`` / ``MOABB_RESULTS``
default to temporary folders too, so nothing is written to the home directory.
Swap ``CrossSessionEvaluation`` for ``WithinSessionEvaluation`` (5-fold CV
inside each day, 5 fits per day instead of 1) to see the easier within-day
numbers.

Measured at the default size (about 2 min on 2 CPU cores, 1 torch thread),
mean accuracy over 2 subjects x 2 folds: TS+LR 23.7 %, window-shape+LR
51.8 %, EEGNet 64.1 %, TLP-EEGNet 74.5 % (chance 12.5 %). That is one seed and
4 folds of 96 test cues (about 5 pts of sampling error each);
``tlp_vs_plain.py`` pairs the two networks over seeds.

Sizes (flag ``--size`` or the environment variable ``SKEEGVID_EXAMPLE_SIZE``):
``tiny`` (smoke test, ~15 s, numbers meaningless), ``default``, ``large`` (5
subjects, 3 days of 192 cues, 60 + 100 epochs; not measured on CPU, meant for
``--device cuda``).

    python examples/moabb_evaluation.py [--size tiny|default|large] [--threads 1] [--device cpu]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

import numpy as np

SIZES = {
    "tiny": dict(n_subjects=1, n_days=2, n_trials_per_day=24, stage1_epochs=1, stage2_epochs=2),
    "default": dict(
        n_subjects=2, n_days=2, n_trials_per_day=96, stage1_epochs=15, stage2_epochs=20
    ),
    "large": dict(
        n_subjects=5, n_days=3, n_trials_per_day=192, stage1_epochs=60, stage2_epochs=100
    ),
}
GRID = (2, 4)
SIGNAL_STRENGTH = 1.0
SFREQ = 256.0  # SimulatedVIG48Dataset's sampling rate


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


def window_shape(X, window_size=256, n_bins=16):
    """Per channel, the mean over a trial's 1-s windows of the window binned in time.

    The simulated gaze steps are locked to the 1-s windows (one out-and-back
    saccade per window), so the mean window shape carries the cell.
    """
    X = np.asarray(X)
    n_windows = X.shape[-1] // window_size
    X = X[..., : n_windows * window_size]
    X = X.reshape(len(X), X.shape[1], n_windows, n_bins, window_size // n_bins)
    return X.mean(axis=(2, 4)).reshape(len(X), -1)


def make_pipelines(size, device):
    from sklearn.linear_model import LogisticRegression
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import FunctionTransformer, StandardScaler

    from skeegvid import EEGVIDClassifier, TLPPretrainer, make_preprocessing
    from skeegvid.baselines import make_ts_lr

    stage1 = TLPPretrainer(
        "EEGNetv4",
        sfreq=SFREQ,
        latent_dim=32,
        lr=1e-3,
        max_epochs=size["stage1_epochs"],
        patience=None,
        device=device,
        random_state=0,
        verbose=0,
    )
    stage2 = dict(
        sfreq=SFREQ,
        lr=1e-3,
        max_epochs=size["stage2_epochs"],
        patience=None,
        device=device,
        random_state=0,
        verbose=0,
    )
    return {
        "TS+LR 8-30Hz": make_ts_lr(SFREQ),
        "window-shape+LR": make_pipeline(
            make_preprocessing(SFREQ),
            FunctionTransformer(window_shape, kw_args=dict(window_size=int(SFREQ))),
            StandardScaler(),
            LogisticRegression(C=0.1, max_iter=2000),
        ),
        "EEGNet": make_pipeline(
            make_preprocessing(SFREQ), EEGVIDClassifier("EEGNetv4", pretrain=False, **stage2)
        ),
        "TLP-EEGNet": make_pipeline(
            make_preprocessing(SFREQ), EEGVIDClassifier("EEGNetv4", pretrain=stage1, **stage2)
        ),
    }


def main(argv=None):
    args = parse_args(argv)
    size = SIZES[args.size]
    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="skeegvid-moabb-") as folder:
        # Before MOABB/MNE are imported: keep their data and results folders off $HOME.
        for var in ("MNE_DATA", "MOABB_RESULTS"):
            os.environ.setdefault(var, os.path.join(folder, var.lower()))
            os.makedirs(os.environ[var], exist_ok=True)
        import torch

        torch.set_num_threads(args.threads)
        from moabb.evaluations import CrossSessionEvaluation

        from skeegvid.datasets import SimulatedVIG48Dataset, make_moabb_paradigm

        dataset = SimulatedVIG48Dataset(
            n_subjects=size["n_subjects"],
            n_days=size["n_days"],
            n_trials_per_day=size["n_trials_per_day"],
            grid_shape=GRID,
            signal_strength=SIGNAL_STRENGTH,
            trial_duration=4.0,
            random_state=0,
        )
        paradigm = make_moabb_paradigm(dataset)  # no MOABB band-pass: skeegvid filters
        evaluation = CrossSessionEvaluation(
            paradigm=paradigm,
            datasets=[dataset],
            hdf5_path=os.path.join(folder, "results"),
            overwrite=True,
        )
        results = evaluation.process(make_pipelines(size, args.device))

    n_classes = GRID[0] * GRID[1]
    chance = 1 / n_classes
    print(
        f"MOABB CrossSessionEvaluation on {dataset.code}: {size['n_subjects']} subject(s) x "
        f"{size['n_days']} days x {size['n_trials_per_day']} cues, {n_classes} classes; "
        f"size {args.size!r}"
    )
    print(f"score: accuracy on the held-out day; chance {chance:.1%}")
    print()
    per_subject = results.groupby(["pipeline", "subject"])["score"].mean().unstack("subject")
    order = ["TS+LR 8-30Hz", "window-shape+LR", "EEGNet", "TLP-EEGNet"]
    subjects = list(per_subject.columns)
    header = f"{'pipeline':<16}" + "".join(f"{'subj ' + str(s):>9}" for s in subjects)
    header += f"{'mean':>9}{'fit time':>10}"
    print(header)
    print("-" * len(header))
    fit_time = results.groupby("pipeline")["time"].sum()
    for name in order:
        row = per_subject.loc[name]
        print(
            f"{name:<16}"
            + "".join(f"{row[s]:>9.1%}" for s in subjects)
            + f"{row.mean():>9.1%}{fit_time[name]:>9.0f}s"
        )
    print(f"{'chance':<16}" + "".join(f"{chance:>9.1%}" for _ in subjects) + f"{chance:>9.1%}")
    means = per_subject.mean(axis=1)
    print()
    gap = {name: 100 * (means[name] - chance) for name in order}
    print(
        f"Reading: above chance by {gap['TS+LR 8-30Hz']:+.0f} pts for TS+LR (covariances are "
        "blind to the sign of the gaze steps, which carries the column), "
        f"{gap['window-shape+LR']:+.0f} for the window-shape pipeline, {gap['EEGNet']:+.0f} "
        f"for EEGNet and {gap['TLP-EEGNet']:+.0f} for TLP-EEGNet."
    )
    print(f"total time: {time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
