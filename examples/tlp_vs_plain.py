"""TLP-EEGNet against its matched plain EEGNet, window and trial level.

The same ``EEGVIDClassifier`` code path trains both: ``pretrain=False`` is the
plain backbone; the default runs Stage 1 first and puts the pretrained body
back under EEGNet's original head (SPEC §7).

    python examples/tlp_vs_plain.py
"""

from sklearn.pipeline import make_pipeline

from skeegvid import EEGVIDClassifier, make_preprocessing
from skeegvid.datasets import simulate_vig48

sim = simulate_vig48(
    n_days=3, n_trials_per_day=80, grid_shape=(2, 2), signal_strength=2.0, random_state=1
)
train = sim.day < 2
X_train = [x for x, keep in zip(sim.X, train) if keep]
X_test = [x for x, keep in zip(sim.X, train) if not keep]

for name, pretrain in [("EEGNet", False), ("TLP-EEGNet", True)]:
    pipe = make_pipeline(
        make_preprocessing(sim.sfreq),
        EEGVIDClassifier(
            "EEGNetv4",
            pretrain=pretrain,
            sfreq=sim.sfreq,
            max_epochs=30,
            patience=8,
            lr=1e-3,
            random_state=0,
            verbose=0,
        ),
    )
    pipe.fit(X_train, sim.y[train])
    clf, X_t = pipe[-1], pipe[:-1].transform(X_test)
    print(
        f"{name:>10}: window {clf.score_windows(X_t, sim.y[~train]):.3f} | "
        f"trial {clf.score(X_t, sim.y[~train]):.3f} | stages {clf.stages_}"
    )
