"""
Grid search over the label guidance ``lambda_cls``
==================================================

Stage 1's loss weighs latent prediction against a weak classification of the
history, ``lambda_cls`` (0.1 by default; the study sweeps 0, 0.1, 0.2 and
0.3, and 0 is latent prediction alone). Because
:class:`~skeegvid.TLPPretrainer` is a scikit-learn transformer, the sweep is
a :class:`~sklearn.model_selection.GridSearchCV` over a Pipeline: the study's
preprocessing, Stage 1, and a linear probe on the trial embeddings.

Data: the VIG-48 simulator on a 2 x 2 grid (chance 25 %), two training days
and one test day. ``GridSearchCV`` splits the training trials itself, so the
preprocessing and Stage 1 are re-fitted inside each fold on its training part
only.
"""

# %%
# Settings
# --------
# ``SKEEGVID_EXAMPLE_SIZE``: ``tiny``, ``default`` or ``full`` (more cues and
# epochs, the study's four values, 3 folds).
import os

import pandas as pd
import torch

SIZE = os.environ.get("SKEEGVID_EXAMPLE_SIZE", "default")
SIZES = {
    "tiny": dict(n_trials_per_day=16, max_epochs=1, grid=[0.0, 0.3], cv=2),
    "default": dict(n_trials_per_day=32, max_epochs=10, grid=[0.0, 0.1, 0.3], cv=2),
    "full": dict(n_trials_per_day=96, max_epochs=60, grid=[0.0, 0.1, 0.2, 0.3], cv=3),
}
size = SIZES[SIZE]
torch.set_num_threads(1)
print(f"size {SIZE!r}: {size}")

# %%
# Data
# ----
from skeegvid.datasets import simulate_vig48

sim = simulate_vig48(
    n_days=3,
    n_trials_per_day=size["n_trials_per_day"],
    grid_shape=(2, 2),
    fixed_duration=4.0,
    random_state=0,
)
train, test = sim.day < 2, sim.day == 2
X_train, y_train, X_test, y_test = sim.X[train], sim.y[train], sim.X[test], sim.y[test]

# %%
# The Pipeline and the grid
# -------------------------
# A step's parameters are addressed as ``<step>__<parameter>``; the step names
# are the lower-cased class names.
from sklearn.linear_model import LogisticRegression
from sklearn.model_selection import GridSearchCV

from skeegvid import TLPPretrainer, make_pipeline, make_preprocessing

probe = make_pipeline(
    make_preprocessing(sim.sfreq),
    TLPPretrainer(
        "EEGNetv4",
        sfreq=sim.sfreq,
        lr=1e-3,
        max_epochs=size["max_epochs"],
        patience=None,
        verbose=0,
        random_state=0,
    ),
    LogisticRegression(max_iter=1000),
)
print(list(probe.named_steps))
search = GridSearchCV(probe, {"tlppretrainer__lambda_cls": size["grid"]}, cv=size["cv"])
search.fit(X_train, y_train)

# %%
# Results
# -------
# ``cv_results_`` holds each value's fold scores; the best value was refitted
# on all training trials and is scored on the held-out day.
table = pd.DataFrame(search.cv_results_)[
    ["param_tlppretrainer__lambda_cls", "mean_test_score", "std_test_score", "mean_fit_time"]
]
print(table.to_string(index=False))
print("best:", search.best_params_)
print(f"held-out day accuracy of the refitted best: {search.score(X_test, y_test):.1%}")

# %%
# The sweep as a figure. With this little data and so few epochs the curve is
# noisy; the study found ``lambda_cls = 0.1`` better than 0 in all 18 of its
# model-dataset pairs, at a far larger budget.
import matplotlib.pyplot as plt

fig, ax = plt.subplots(figsize=(5, 3.2), layout="constrained")
ax.errorbar(
    table["param_tlppretrainer__lambda_cls"].astype(float),
    table["mean_test_score"],
    yerr=table["std_test_score"],
    marker="o",
    capsize=3,
)
ax.axhline(0.25, color="k", ls="--", label="chance")
ax.set_xlabel("lambda_cls")
ax.set_ylabel("cross-validated accuracy")
ax.legend()
plt.show()
