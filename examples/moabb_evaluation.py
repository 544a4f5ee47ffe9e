"""TLP pipelines inside MOABB's CrossSessionEvaluation, on the simulated MOABB dataset.

Results go to a temporary folder (``hdf5_path``), never the home directory.

    python examples/moabb_evaluation.py
"""

import tempfile

from moabb.evaluations import CrossSessionEvaluation
from sklearn.pipeline import make_pipeline

from skeegvid import EEGVIDClassifier, make_preprocessing
from skeegvid.datasets import SimulatedVIG48Dataset, make_moabb_paradigm

dataset = SimulatedVIG48Dataset(
    n_subjects=2, n_days=2, n_trials_per_day=64, grid_shape=(1, 2), signal_strength=3.0
)
paradigm = make_moabb_paradigm(dataset)
common = dict(sfreq=256, max_epochs=15, patience=5, lr=1e-3, random_state=0, verbose=0)
pipelines = {
    "TLP-EEGNet": make_pipeline(make_preprocessing(256), EEGVIDClassifier("EEGNetv4", **common)),
    "EEGNet": make_pipeline(
        make_preprocessing(256), EEGVIDClassifier("EEGNetv4", pretrain=False, **common)
    ),
}
with tempfile.TemporaryDirectory() as folder:
    evaluation = CrossSessionEvaluation(
        paradigm=paradigm, datasets=[dataset], hdf5_path=folder, overwrite=True
    )
    results = evaluation.process(pipelines)
print(results.groupby("pipeline")["score"].agg(["mean", "std"]))
