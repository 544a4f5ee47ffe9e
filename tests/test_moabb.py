"""The estimators run directly inside MOABB's evaluations (offline, temp folders)."""

import numpy as np
import pytest
from sklearn.linear_model import LogisticRegression
from sklearn.pipeline import make_pipeline

from skeegvid import EEGVIDClassifier, TLPPretrainer, make_preprocessing

FAST = dict(window_size=128, latent_dim=16, batch_size=32, verbose=0, max_epochs=1)


@pytest.fixture(scope="module")
def fake():
    from moabb.datasets.fake import FakeDataset
    from moabb.paradigms import LeftRightImagery

    dataset = FakeDataset(
        event_list=("left_hand", "right_hand"),
        n_sessions=2,
        n_runs=1,
        n_subjects=2,
        n_events=20,
        channels=("C3", "Cz", "C4"),
        sfreq=128,
        seed=0,
    )
    return dataset, LeftRightImagery()


def _pipelines():
    return {
        "TLP-EEGNet": make_pipeline(
            make_preprocessing(sfreq=128.0), EEGVIDClassifier("EEGNetv4", sfreq=128, **FAST)
        ),
        "EEGNet": make_pipeline(
            make_preprocessing(sfreq=128.0),
            EEGVIDClassifier("EEGNetv4", pretrain=False, sfreq=128, **FAST),
        ),
        "probe": make_pipeline(
            make_preprocessing(sfreq=128.0),
            TLPPretrainer("EEGNetv4", sfreq=128, **FAST),
            LogisticRegression(),
        ),
    }


@pytest.mark.parametrize(
    "evaluation", ["WithinSessionEvaluation", "CrossSessionEvaluation", "CrossSubjectEvaluation"]
)
def test_moabb_evaluations_run_the_estimators(fake, evaluation, tmp_path):
    import moabb.evaluations as evaluations

    dataset, paradigm = fake
    kwargs = dict(paradigm=paradigm, datasets=[dataset], overwrite=True, hdf5_path=str(tmp_path))
    if evaluation == "WithinSessionEvaluation":
        kwargs["n_splits"] = 2
    pipelines = _pipelines()
    if evaluation != "CrossSessionEvaluation":
        pipelines.pop("probe")  # keep the test short: one evaluation runs all three
    result = getattr(evaluations, evaluation)(**kwargs).process(pipelines)
    assert set(result["pipeline"]) == set(pipelines)
    assert np.all((result["score"] >= 0) & (result["score"] <= 1))
