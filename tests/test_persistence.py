"""Pickle and the pickle-free format: round trips give identical predictions."""

import json
import pickle
import warnings

import numpy as np
import pytest
import torch
from _data import planted_trials
from sklearn.linear_model import LogisticRegression
from sklearn.pipeline import make_pipeline
from skorch.callbacks import Callback, EarlyStopping

from skeegvid import (
    CandidateSelector,
    EEGVIDClassifier,
    TLPPretrainer,
    calibrate,
    make_preprocessing,
)
from skeegvid.persistence import MANIFEST, VersionMismatchWarning, load, save

FAST = dict(window_size=64, latent_dim=16, batch_size=32, verbose=0, max_epochs=1, random_state=0)
BACKBONES = {
    "EEGNetv4": {},
    "ShallowFBCSPNet": dict(pool_time_length=16, pool_time_stride=8),
    "eegvid": dict(emb_dim=16, n_layers=1, n_heads=2, pool=8),
}


@pytest.fixture(scope="module")
def data():
    return planted_trials(n_trials=12, n_windows=3, seed=0)


@pytest.fixture(scope="module", params=list(BACKBONES))
def fitted(request, data):
    """A two-stage classifier (so also a fitted pretrainer) for each backbone, and its outputs."""
    X, y = data
    labels = np.array(["left", "right"])[y]
    clf = EEGVIDClassifier(request.param, module_kwargs=BACKBONES[request.param] or None, **FAST)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        clf.fit(X, labels)
    return clf, _outputs_of(clf, X)


def _outputs_of(clf, X):
    # Trial probabilities and labels derive from the window logits: compare those.
    return clf.predict_proba_windows(X), clf.pretrainer_.transform_windows(X)


def _same_fit(ref, b, X):
    a, outputs = ref
    for expected, got in zip(outputs, _outputs_of(b, X)):
        np.testing.assert_array_equal(expected, got)
    for name in ["classes_", "train_events_", "val_events_"]:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
        assert getattr(a, name).dtype == getattr(b, name).dtype
    for name in ["n_chans_", "window_size_", "sfreq_", "ch_names_", "stages_", "tlp_decoder_"]:
        assert getattr(a, name) == getattr(b, name)
    assert a.history_.to_list() == b.history_.to_list()
    assert a.pretrainer_.history_.to_list() == b.pretrainer_.history_.to_list()
    for (ka, va), (kb, vb) in zip(a.module_.state_dict().items(), b.module_.state_dict().items()):
        assert ka == kb
        torch.testing.assert_close(va, vb, rtol=0, atol=0)


def test_pickle_round_trip(fitted, data):
    X, _ = data
    restored = pickle.loads(pickle.dumps(fitted[0]))
    _same_fit(fitted, restored, X)
    assert restored.predict(X).tolist() == fitted[0].predict(X).tolist()


@pytest.mark.parametrize("suffix", ["", ".zip"])
def test_safe_round_trip(fitted, data, tmp_path, suffix):
    X, _ = data
    clf = fitted[0]
    path = tmp_path / f"model{suffix}"
    clf.save(path)
    restored = EEGVIDClassifier.load(path)
    _same_fit(fitted, restored, X)
    assert restored.get_params()["module"] == clf.get_params()["module"]
    if not suffix:
        assert sorted(p.name for p in path.iterdir()) == [
            "arrays.safetensors",
            MANIFEST,
            "weights.safetensors",
        ]
        tree = json.loads((path / MANIFEST).read_text())["object"]
        assert tree["state"]["classes_"]["data"] == ["left", "right"]
        assert tree["state"]["classes_"]["dtype"].startswith("<U")
    # the pretrainer alone, and the class-checking loader
    clf.pretrainer_.save(tmp_path / "pre")
    pre = TLPPretrainer.load(tmp_path / "pre")
    np.testing.assert_array_equal(pre.transform_windows(X), fitted[1][1])
    with pytest.raises(TypeError, match="not a TLPPretrainer"):
        TLPPretrainer.load(path)


def test_calibrated_decoder_keeps_shared_pretrainer(data, tmp_path):
    X, y = data
    base = EEGVIDClassifier("EEGNetv4", **FAST).fit(X, y)
    new = calibrate(base, X[:6], y[:6])
    save(new, tmp_path / "cal")
    loaded = load(tmp_path / "cal")
    # FrozenEstimator(pretrainer) in the params and pretrainer_ are one object again
    assert loaded.pretrain.estimator is loaded.pretrainer_
    np.testing.assert_array_equal(loaded.predict_proba(X), new.predict_proba(X))


def test_pipeline_and_selector_round_trip(data, tmp_path):
    X, y = data
    pipe = make_pipeline(
        make_preprocessing(64.0, h_freq=20.0),
        TLPPretrainer("EEGNetv4", **FAST),
        LogisticRegression(max_iter=200),
    ).fit(X, y)
    for restored in [pickle.loads(pickle.dumps(pipe)), load(save(pipe, tmp_path / "pipe"))]:
        np.testing.assert_array_equal(restored.predict_proba(X), pipe.predict_proba(X))
        np.testing.assert_array_equal(restored[0][-1].mean_, pipe[0][-1].mean_)

    X4, y4 = planted_trials(n_trials=12, n_windows=2, n_classes=4, seed=1)
    dec = EEGVIDClassifier("EEGNetv4", pretrain=False, grid_shape=(2, 2), **FAST).fit(X4, y4)
    sel = CandidateSelector(dec, grid_shape=(2, 2)).fit(X4, y4)
    cands = [[0, 3], [1, 2, 3]] * 6
    for restored in [pickle.loads(pickle.dumps(sel)), load(save(sel, tmp_path / "sel.zip"))]:
        np.testing.assert_array_equal(restored.predict(X4, cands), sel.predict(X4, cands))
        np.testing.assert_array_equal(
            restored.predict_windows(X4, cands), sel.predict_windows(X4, cands)
        )
        assert restored.decoder_ is restored.decoder  # one object, as before


def test_unfitted_estimator_and_trusted_callbacks(tmp_path):
    est = TLPPretrainer("EEGNetv4", lambda_cls=0.3, callbacks=[EarlyStopping(patience=3)])
    restored = load(save(est, tmp_path / "unfitted"))
    params = restored.get_params()
    assert params["lambda_cls"] == 0.3 and params["module"] == "EEGNetv4"
    assert isinstance(params["callbacks"][0], EarlyStopping)
    assert params["callbacks"][0].patience == 3
    assert not hasattr(restored, "module_")


class _UserCallback(Callback):
    pass


def test_module_instance_and_custom_callbacks_are_refused(tmp_path):
    from braindecode.models import EEGNet

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        instance = EEGNet(n_chans=3, n_outputs=2, n_times=64)
    with pytest.raises(TypeError, match="pass the module as a class or a name"):
        save(EEGVIDClassifier(instance), tmp_path / "a")
    with pytest.raises(TypeError, match=r"callbacks\[0\].*_UserCallback"):
        save(TLPPretrainer(callbacks=[_UserCallback()]), tmp_path / "b")
    assert not (tmp_path / "a").exists()


@pytest.fixture(scope="module")
def small_save(data, tmp_path_factory):
    X, y = data
    clf = EEGVIDClassifier("EEGNetv4", pretrain=False, **FAST).fit(X, y)
    path = save(clf, tmp_path_factory.mktemp("saves") / "clf")
    return clf, path


def _rewrite_manifest(src, dst, edit):
    import shutil

    shutil.copytree(src, dst)
    manifest = json.loads((dst / MANIFEST).read_text())
    edit(manifest)
    (dst / MANIFEST).write_text(json.dumps(manifest))
    return dst


def test_version_is_recorded_and_checked(small_save, data, tmp_path):
    from skeegvid import __version__

    clf, path = small_save
    X, _ = data
    assert json.loads((path / MANIFEST).read_text())["skeegvid_version"] == __version__
    major, minor, *_ = __version__.split(".")

    def set_version(v):
        return lambda m: m.__setitem__("skeegvid_version", v)

    other = _rewrite_manifest(path, tmp_path / "minor", set_version(f"{major}.{int(minor) + 1}.0"))
    with pytest.raises(ValueError, match=r"written by skeegvid .*check_version=False"):
        load(other)
    with pytest.warns(VersionMismatchWarning, match="minor versions"):
        restored = load(other, check_version=False)
    np.testing.assert_array_equal(restored.predict_proba(X), clf.predict_proba(X))
    patch = _rewrite_manifest(path, tmp_path / "patch", set_version(f"{major}.{minor}.99"))
    with warnings.catch_warnings():
        warnings.simplefilter("error", VersionMismatchWarning)
        load(patch)  # a patch release reads it silently
    newer = _rewrite_manifest(
        path, tmp_path / "newer", lambda m: m.__setitem__("format_version", 99)
    )
    with pytest.raises(ValueError, match="newer"):
        load(newer)


def test_bad_files_give_clear_errors(small_save, tmp_path):
    _, path = small_save
    with pytest.raises(FileNotFoundError, match="No skeegvid save"):
        load(tmp_path / "missing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(FileNotFoundError, match="not a skeegvid save folder"):
        load(tmp_path / "empty")
    (tmp_path / "junk.zip").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="neither"):
        load(tmp_path / "junk.zip")

    def untrusted(m):
        m["object"]["class"]["module"] = "os"

    with pytest.raises(ValueError, match="trusted"):
        load(_rewrite_manifest(path, tmp_path / "evil", untrusted))
    corrupt = _rewrite_manifest(path, tmp_path / "corrupt", lambda m: None)
    (corrupt / "weights.safetensors").write_bytes(b"\x00" * 10)
    with pytest.raises(ValueError, match="corrupt"):
        load(corrupt)

    def wrong_arch(m):  # the weights no longer fit the network rebuilt from the params
        m["object"]["params"]["module"] = "ShallowFBCSPNet"
        m["object"]["params"]["module_kwargs"] = {
            "__kind__": "dict",
            "keys": ["pool_time_length", "pool_time_stride"],
            "values": [16, 8],
        }

    with pytest.raises(ValueError, match="do not fit"):
        load(_rewrite_manifest(path, tmp_path / "arch", wrong_arch))
    with pytest.raises(FileExistsError, match="overwrite=True"):
        save(small_save[0], path)


def test_load_leaves_global_rng_and_sets_device(small_save):
    clf, path = small_save
    before = torch.get_rng_state()
    restored = load(path, device="cpu")
    assert torch.equal(before, torch.get_rng_state())
    assert restored.device == "cpu"
    assert next(restored.module_.parameters()).device.type == "cpu"
    assert restored.module_.training == clf.module_.training


# ----------------------------------------------------------------------------- checkpoints
class _Interrupt(Callback):
    """Stop the fit at the start of epoch ``at`` (a crash, or Ctrl-C)."""

    def __init__(self, at=3, error=RuntimeError):
        self.at = at
        self.error = error

    def on_epoch_begin(self, net, **kwargs):
        if len(net.history) == self.at:
            raise self.error("interrupted")


def _resumable(kind, callbacks):
    # a large lr so that every epoch improves the validation loss: the best epoch
    # (restored by early stopping) is then one trained after the interruption
    params = dict(FAST, max_epochs=4, lr=1e-2, callbacks=callbacks)
    if kind == "TLPPretrainer":
        return TLPPretrainer("EEGNetv4", **params)
    return EEGVIDClassifier("EEGNetv4", pretrain=False, **params)


def _outputs(est, X):
    return est.transform(X) if isinstance(est, TLPPretrainer) else est.predict_proba(X)


@pytest.mark.parametrize(
    ("kind", "error"),
    [("TLPPretrainer", RuntimeError), ("EEGVIDClassifier", KeyboardInterrupt)],
)
def test_interrupted_fit_resumes_to_the_same_result(data, tmp_path, kind, error):
    from skeegvid.callbacks import TrainingCheckpoint

    X, y = data
    reference = _resumable(kind, None).fit(X, y)
    first = _resumable(kind, [TrainingCheckpoint(tmp_path), _Interrupt(3, error)])
    if error is RuntimeError:  # a crash propagates
        with pytest.raises(RuntimeError, match="interrupted"):
            first.fit(X, y)
    else:  # skorch ends a Ctrl-C'd fit quietly, after 2 of 4 epochs
        first.fit(X, y)
        assert len(first.history_) == 3  # the third epoch was cut short
    ckpt = TrainingCheckpoint(tmp_path)
    resumed = _resumable(kind, [ckpt]).fit(X, y)
    assert ckpt.resumed_from_ == 2
    # the restored epoch is the last, so the result depends on epochs 3-4 (Stage 1's early
    # stopping watches its selection score, Stage 2's the validation loss)
    monitored = reference.history_[
        :, "valid_selection" if kind == "TLPPretrainer" else "valid_loss"
    ]
    assert reference.selected_epoch_ > 2 and monitored[-1] <= min(monitored)
    assert resumed.history_[:, "train_loss"] == pytest.approx(
        reference.history_[:, "train_loss"], rel=0, abs=0
    )
    assert resumed.history_[:, "valid_loss"] == reference.history_[:, "valid_loss"]
    np.testing.assert_array_equal(_outputs(resumed, X), _outputs(reference, X))

    # a finished run restores its final state and trains no further epoch
    again = TrainingCheckpoint(tmp_path)
    done = _resumable(kind, [again]).fit(X, y)
    assert again.resumed_from_ == 4 and len(done.history_) == 4
    np.testing.assert_array_equal(_outputs(done, X), _outputs(reference, X))
    # another run's checkpoint is refused
    with pytest.raises(ValueError, match="belongs to another training run"):
        _resumable(kind, [TrainingCheckpoint(tmp_path)]).fit(X[:, :, :128], y)
