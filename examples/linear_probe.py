"""Linear probe on Stage 1 embeddings: ``Pipeline([preprocessing, TLPPretrainer(EEGNetv4), LR])``.

Runs offline on the simulated VIG-48 task reduced to a 2 x 2 grid (4 classes),
training on the first days and testing on the last one.

    python examples/linear_probe.py
"""

import numpy as np
from sklearn.linear_model import LogisticRegression
from sklearn.pipeline import Pipeline

from skeegvid import EEGNetv4, TLPPretrainer, make_preprocessing
from skeegvid.datasets import simulate_vig48

sim = simulate_vig48(
    n_days=3, n_trials_per_day=80, grid_shape=(2, 2), signal_strength=2.0, random_state=0
)
train = sim.day < 2
X_train = [x for x, keep in zip(sim.X, train) if keep]
X_test = [x for x, keep in zip(sim.X, train) if not keep]

probe = Pipeline(
    [
        ("preprocessing", make_preprocessing(sim.sfreq)),
        (
            "tlp",
            TLPPretrainer(
                EEGNetv4,
                sfreq=sim.sfreq,
                latent_dim=32,
                max_epochs=20,
                patience=5,
                lr=1e-3,
                random_state=0,
                verbose=0,
            ),
        ),
        ("probe", LogisticRegression(max_iter=1000)),
    ]
)
probe.fit(X_train, sim.y[train])
print(
    f"Cross-day trial accuracy of the linear probe: {probe.score(X_test, sim.y[~train]):.3f} "
    f"(chance {1 / 4:.3f})"
)
print(
    "Stage 1 epochs:",
    len(probe.named_steps["tlp"].history_),
    "| embedding size:",
    probe[:-1].transform(X_test[:1]).shape[1],
)
np.set_printoptions(precision=3)
