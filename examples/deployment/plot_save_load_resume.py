"""
Save, load, and resume an interrupted fit
=========================================

Two things a trained model needs before it is useful outside one Python
session:

* **saving and loading** without pickle: :func:`skeegvid.persistence.save`
  writes a folder (or a ``.zip``) of JSON and safetensors, and
  :func:`skeegvid.persistence.load` rebuilds the estimators from their
  parameters and the networks from their weights; loading never runs code
  from the file;
* **resuming** a fit cut short by a crash, a pre-emption or Ctrl-C:
  :class:`skeegvid.callbacks.TrainingCheckpoint` saves the network, the
  optimiser, the random generators and the early-stopping state every epoch,
  and the same ``fit`` call again continues where it stopped, to the same
  result as one uninterrupted fit.

See :doc:`/reliability` for what each guarantee covers and which test checks it.
"""

# %%
# Settings and data
# -----------------
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np
import torch

SIZE = os.environ.get("SKEEGVID_EXAMPLE_SIZE", "default")
SIZES = {
    "tiny": dict(n_trials_per_day=16, max_epochs=3, interrupt_at=1),
    "default": dict(n_trials_per_day=48, max_epochs=12, interrupt_at=5),
    "full": dict(n_trials_per_day=192, max_epochs=60, interrupt_at=20),
}
size = SIZES[SIZE]
torch.set_num_threads(1)
print(f"size {SIZE!r}: {size}")
workdir = Path(tempfile.mkdtemp(prefix="skeegvid-example-"))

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
# Fit, save, load
# ---------------
# A Pipeline of the preprocessing and a plain EEGNet decoder (Stage 2 only,
# to keep this example short; a two-stage decoder saves the same way).
from skeegvid import EEGVIDClassifier, make_pipeline, make_preprocessing
from skeegvid.persistence import load, save


def make_decoder(callbacks=None):
    return EEGVIDClassifier(
        "EEGNetv4",
        pretrain=False,
        sfreq=sim.sfreq,
        lr=1e-3,
        max_epochs=size["max_epochs"],
        patience=None,
        random_state=0,
        verbose=0,
        callbacks=callbacks,
    )


clf = make_pipeline(make_preprocessing(sim.sfreq), make_decoder()).fit(X_train, y_train)
save(clf, workdir / "model")
print("saved:", sorted(p.name for p in (workdir / "model").iterdir()))
loaded = load(workdir / "model")
same = np.array_equal(clf.predict_proba(X_test), loaded.predict_proba(X_test))
print(f"loaded model gives identical probabilities: {same}")
print(
    f"test accuracy: trial {loaded.score(X_test, y_test):.1%}, "
    f"window {loaded.score_windows(X_test, y_test):.1%}"
)

# %%
# An interrupted fit
# ------------------
# A skorch callback stands in for Ctrl-C: it raises ``KeyboardInterrupt`` at
# the start of an epoch. skorch ends the fit quietly, as after a real Ctrl-C;
# the checkpoint holds the last finished epoch.
from skorch.callbacks import Callback

from skeegvid.callbacks import TrainingCheckpoint


class CtrlC(Callback):
    """Interrupt the fit at the start of epoch ``at``."""

    def __init__(self, at):
        self.at = at

    def on_epoch_begin(self, net, **kwargs):
        if len(net.history) == self.at + 1:
            raise KeyboardInterrupt


folder = workdir / "checkpoint"
first = make_decoder([TrainingCheckpoint(folder), CtrlC(size["interrupt_at"])])
first.fit(X_train, y_train)
print(f"interrupted after {size['interrupt_at']} of {size['max_epochs']} epochs")

# %%
# Resume
# ------
# The same ``fit`` with a checkpoint on the same folder restores everything
# and trains only the epochs left. An uninterrupted fit is the reference.
checkpoint = TrainingCheckpoint(folder)
resumed = make_decoder([checkpoint]).fit(X_train, y_train)
reference = make_decoder().fit(X_train, y_train)
print(f"resumed from epoch {checkpoint.resumed_from_}, {len(resumed.history_)} epochs in all")
same_losses = resumed.history_[:, "valid_loss"] == reference.history_[:, "valid_loss"]
same_proba = np.array_equal(resumed.predict_proba(X_test), reference.predict_proba(X_test))
print(f"same validation losses as an uninterrupted fit: {same_losses}")
print(f"same predictions as an uninterrupted fit: {same_proba}")
shutil.rmtree(workdir)
