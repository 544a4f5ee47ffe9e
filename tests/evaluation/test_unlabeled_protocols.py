"""Unlabelled EEG in the protocols: transductive Stage 1, hidden labels, and their leakage."""

from __future__ import annotations

import hashlib
import warnings

import numpy as np
import pandas as pd
import pytest
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.pipeline import make_pipeline

from skeegvid import EEGVIDClassifier
from skeegvid.evaluation.protocols import leave_one_subject_out, pooled_cross_session
from skeegvid.evaluation.report import make_report
from skeegvid.evaluation.runner import run_benchmark
from skeegvid.evaluation.semisupervised import fit_set, labeled_subset
from skeegvid.labels import unlabeled_mask
from skeegvid.preprocessing import make_preprocessing

from .test_runner import _tiny_dataset

#: What the recording estimators were fitted on, per tag.
SEEN: dict[str, list] = {}


class LabelRecorder(ClassifierMixin, BaseEstimator):
    """Records the trials (by bytes) and the labels it is fitted on."""

    def __init__(self, tag: str = "rec", random_state=None):
        self.tag = tag
        self.random_state = random_state

    def fit(self, X, y):
        keys = [hashlib.sha1(np.ascontiguousarray(x).tobytes()).hexdigest() for x in X]
        SEEN.setdefault(self.tag, []).append((keys, list(y)))
        labels = np.asarray([v for v, u in zip(y, unlabeled_mask(y), strict=True) if not u])
        self.classes_ = np.unique(labels)
        return self

    def predict(self, X):
        return np.full(len(X), self.classes_[0])


class StateRecorder(EEGVIDClassifier):
    """An EEGVIDClassifier that records the bytes of its fitted weights."""

    def fit(self, X, y):
        super().fit(X, y)
        digest = hashlib.sha256()
        for module in (self.module_, self.pretrainer_.module_):
            for name, value in module.state_dict().items():
                digest.update(name.encode() + value.detach().numpy().tobytes())
        SEEN.setdefault("state", []).append(digest.hexdigest())
        return self


@pytest.fixture(autouse=True)
def _clear():
    SEEN.clear()
    yield
    SEEN.clear()


def _data():
    data = _tiny_dataset(sfreq=64.0)
    return data.X, data.y, data.metadata


def test_fit_set_appends_the_test_eeg_without_labels():
    X, y, meta = _data()
    train = (meta.session == "01T").to_numpy()
    X_fit, y_fit = fit_set(X, y, train, ~train, stage1_data="train+test")
    assert len(X_fit) == len(X) and np.array_equal(X_fit[: train.sum()], X[train])
    assert np.array_equal(X_fit[train.sum() :], X[~train])
    assert list(y_fit[: train.sum()]) == list(y[train])
    assert all(v is None for v in y_fit[train.sum() :])
    same = fit_set(X, y, train, ~train)  # the study's setting returns the labels untouched
    assert same[1].dtype == y.dtype and np.array_equal(same[1], y[train])
    with pytest.raises(ValueError, match="stage1_data"):
        fit_set(X, y, train, ~train, stage1_data="test")
    with pytest.raises(ValueError, match="label_fraction"):
        fit_set(X, y, train, ~train, label_fraction=0)


def test_label_fraction_keeps_a_share_of_each_subject():
    groups = np.repeat([1, 2], [20, 40])
    keep = labeled_subset(groups, 0.25, seed=0)
    assert keep[groups == 1].sum() == 5 and keep[groups == 2].sum() == 10
    assert np.array_equal(keep, labeled_subset(groups, 0.25, seed=0))  # paired across arms
    assert not np.array_equal(keep, labeled_subset(groups, 0.25, seed=1))
    assert labeled_subset(groups, 0.01, seed=0).sum() == 2  # at least one per subject


def test_test_and_hidden_labels_never_reach_fit():
    X, y, meta = _data()
    is_test = (meta.session == "02E").to_numpy()
    y_other = y.copy()
    y_other[is_test] = 1 - y_other[is_test]  # every test label changed
    for labels in (y, y_other):
        pooled_cross_session(
            (X, labels, meta),
            LabelRecorder(),
            seeds=(0,),
            verbose=False,
            stage1_data="train+test",
            label_fraction=0.5,
        )
    (keys_a, y_a), (keys_b, y_b) = SEEN["rec"]
    assert keys_a == keys_b and y_a == y_b  # same trials, same labels
    n_train = int((~is_test).sum())
    assert len(keys_a) == len(X) and all(v is None for v in y_a[n_train:])
    assert sum(v is not None for v in y_a) == n_train // 2

    # the hidden half: changing its labels changes nothing either
    hidden = np.flatnonzero(~is_test)[[v is None for v in y_a[:n_train]]]
    y_hidden = y.copy()
    y_hidden[hidden] = 1 - y_hidden[hidden]
    pooled_cross_session(
        (X, y_hidden, meta), LabelRecorder(), seeds=(0,), verbose=False, label_fraction=0.5
    )
    pooled_cross_session(
        (X, y, meta), LabelRecorder(), seeds=(0,), verbose=False, label_fraction=0.5
    )
    assert SEEN["rec"][2][1] == SEEN["rec"][3][1]
    # the guard can fail: a visible training label does reach fit
    visible = np.flatnonzero(~is_test)[[v is not None for v in y_a[:n_train]]][0]
    y_visible = y.copy()
    y_visible[visible] = 1 - y_visible[visible]
    pooled_cross_session(
        (X, y_visible, meta), LabelRecorder(), seeds=(0,), verbose=False, label_fraction=0.5
    )
    assert SEEN["rec"][4][1] != SEEN["rec"][3][1]


def test_transductive_fit_is_bit_identical_whatever_the_test_labels():
    X, y, meta = _data()
    is_test = (meta.session == "02E").to_numpy()
    rng = np.random.default_rng(0)
    y_other = y.copy()
    y_other[is_test] = rng.permutation(y_other[is_test])
    clf = StateRecorder(
        "EEGNetv4", window_size=64, latent_dim=8, batch_size=32, max_epochs=1, verbose=0
    )
    est = make_pipeline(make_preprocessing(64.0, h_freq=20.0), clf)
    frames = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for labels, data in [(y, "train+test"), (y_other, "train+test"), (y, "train")]:
            frames.append(
                pooled_cross_session(
                    (X, labels, meta), est, seeds=(0,), verbose=False, stage1_data=data
                )
            )
    a, b, train_only = SEEN["state"]
    assert a == b  # the test labels cannot have been read
    assert a != train_only  # the guard: the test EEG did change Stage 1
    assert set(frames[0].stage1_data) == {"train+test"} and set(frames[2].stage1_data) == {"train"}
    assert frames[0].n_labeled_trials.iloc[0] == frames[0].n_train_trials.iloc[0]


def test_loso_puts_the_held_out_subjects_eeg_in_stage1_only():
    X, y, meta = _data()
    df = leave_one_subject_out(
        (X, y, meta), LabelRecorder(), seeds=(0,), verbose=False, stage1_data="train+test"
    )
    assert list(df.subject) == ["1", "2"]
    for (keys, labels), subject in zip(SEEN["rec"], (1, 2), strict=True):
        n_held = int((meta.subject == subject).sum())
        assert len(keys) == len(X) and all(v is None for v in labels[-n_held:])
        assert not any(v is None for v in labels[:-n_held])


def test_runner_keys_and_report_of_the_unlabelled_configurations(tmp_path):
    data = _tiny_dataset(sfreq=100.0)
    kw = dict(models="eegnet", seeds="0", out=tmp_path, verbose=False, max_epochs=2, patience=2)
    frame = run_benchmark(
        data,
        "pooled",
        pretrain="both",
        stage1_data="train,train+test",
        label_fraction="0.5,1",
        raise_errors=True,
        **kw,
    )
    runs = frame[frame.subject == "all"]
    configs = set(zip(runs.pretrain, runs.stage1_data, runs.label_fraction, strict=True))
    assert configs == {
        ("no", "train", "0.5"),
        ("yes", "train", "0.5"),
        ("yes", "train+test", "0.5"),
        ("no", "train", "1"),
        ("yes", "train", "1"),
        ("yes", "train+test", "1"),
    }
    half = runs[runs.label_fraction == "0.5"]
    assert (half.n_labeled_trials == half.n_train_trials // 2).all()
    again = run_benchmark(
        data, "pooled", stage1_data="train,train+test", label_fraction="0.5,1", **kw
    )
    assert len(again) == len(frame)  # every key was found: nothing ran twice
    text = make_report(tmp_path / "results.csv").read_text()
    assert "## Unlabelled EEG in Stage 1" in text
    assert "TLP + test EEG vs TLP (train only)" in text
    assert "TLP vs plain on the labelled part" in text
    assert (tmp_path / "label_scarcity.png").read_bytes()[:4] == b"\x89PNG"
    study = text.split("## Unlabelled EEG")[0]
    assert "train+test" not in study  # never among the study-faithful rows


def test_old_results_files_read_as_the_study_setting(tmp_path):
    from skeegvid.evaluation.results import _append, _read_results

    old = pd.DataFrame(
        [{"dataset": "d", "protocol": "pooled", "model": "m", "pretrain": "no", "seed": 0,
          "subject": "all", "n_train_trials": 10, "window_accuracy": 0.5,
          "trial_accuracy": 0.5, "fold": "all", "budget": "quick"}]
    )  # fmt: skip
    path = tmp_path / "results.csv"
    old.to_csv(path, index=False)
    frame = _read_results(path)
    assert frame.stage1_data.tolist() == ["train"] and frame.label_fraction.tolist() == ["1"]
    _append(path, frame.assign(seed=1, label_fraction="0.5"))
    both = _read_results(path)
    assert both.seed.tolist() == [0, 1] and both.label_fraction.tolist() == ["1", "0.5"]


def test_a_file_without_the_stage1_columns_reads_with_their_defaults(tmp_path):
    """The report and the runner's resume read the same defaults (one place)."""
    from skeegvid.evaluation.report import _load
    from skeegvid.evaluation.results import NA, _done_keys, _read_results

    path = tmp_path / "results.csv"
    path.write_text(
        "dataset,protocol,model,pretrain,seed,subject,n_train_trials,window_accuracy,"
        "trial_accuracy,fold,objective\n"
        "d,pooled,m,no,0,all,10,0.5,0.5,all,\n"
        "d,pooled,m,yes,0,all,10,0.6,0.6,all,\n"
    )
    frame = _read_results(path)
    assert frame.lambda_cls.tolist() == [NA, NA] and frame.predictor.tolist() == [NA, NA]
    assert frame.objective.tolist() == [NA, "full"]  # an empty TLP objective is the full one
    assert frame.budget.tolist() == ["", ""]
    # the plain run is found on resume under the key the runner plans for it
    assert ("d", "pooled", "m", "no", "0", NA, NA, NA, "train", "1", "all", "") in _done_keys(frame)
    report = _load(path)
    assert report.objective.tolist() == [NA, "full"] and report.budget.tolist() == ["", ""]


def test_scarcity_legend_gives_the_range_of_seeds_where_the_points_differ():
    from skeegvid.evaluation.unlabeled_report import _seeds_label

    assert _seeds_label([3, 3, 3]) == "3 seeds"
    assert _seeds_label([3, 3, 5]) == "3–5 seeds"  # the 100 % point has the study grid's 5
