"""A benchmark fit interrupted in either stage resumes from its checkpoint to the same model."""

from __future__ import annotations

import numpy as np
import pytest
from skorch.callbacks import Callback

from skeegvid.evaluation.fitting import resumed_seconds
from skeegvid.evaluation.grid import make_estimator

from .test_runner import _tiny_dataset


class _Interrupt(Callback):
    """Raise after epoch ``k`` (the checkpoint before it has saved that epoch)."""

    def __init__(self, k: int):
        self.k = k

    def on_epoch_end(self, net, **kwargs):  # noqa: D102
        if len(net.history) == self.k:
            raise RuntimeError(f"interrupted after epoch {self.k}")


def _estimator(folder, interrupt=None, model="eegnet"):
    est = make_estimator(
        model,
        pretrain=True,
        seed=0,
        sfreq=100.0,
        max_epochs=4,
        patience=4,
        checkpoint_dir=folder,
        batch_size=16,
    )
    if interrupt is not None:
        stage, k = interrupt
        name = "classifier__pretrain__callbacks" if stage == 1 else "classifier__callbacks"
        callbacks = est.get_params()[name]
        est.set_params(**{name: [*callbacks, _Interrupt(k)]})
    return est


# a braindecode backbone (TLP-EEGNet) and the EEG-VID encoder (its EMA target,
# intent Transformer and statistical branch all restore)
@pytest.fixture(scope="module", params=["eegnet", "eegvid"])
def uninterrupted(request, tmp_path_factory):
    model = request.param
    data = _tiny_dataset(sfreq=100.0)
    X, y = data.X[:64], data.y[:64]
    plain = make_estimator(
        model, pretrain=True, seed=0, sfreq=100.0, max_epochs=4, patience=4, batch_size=16
    ).fit(X, y)
    expected = plain.predict_proba(X)
    # checkpointing every epoch changes nothing
    whole = _estimator(tmp_path_factory.mktemp("whole"), model=model).fit(X, y)
    np.testing.assert_array_equal(whole.predict_proba(X), expected)
    assert resumed_seconds(whole) == 0.0  # ran in one go
    return X, y, expected, whole.named_steps["classifier"].n_epochs_, model


@pytest.mark.parametrize("interrupt", [(1, 2), (2, 3)], ids=["stage1", "stage2"])
def test_interrupted_fit_resumes_to_the_uninterrupted_probabilities(
    tmp_path, uninterrupted, interrupt
):
    X, y, expected, n_epochs, model = uninterrupted

    folder = tmp_path / "cut"
    with pytest.raises(RuntimeError, match="interrupted"):
        _estimator(folder, interrupt, model).fit(X, y)
    stage = f"stage{interrupt[0]}"
    assert (folder / stage / "training_checkpoint.pt").is_file()
    resumed = _estimator(folder, model=model).fit(X, y)  # a new process would build it anew
    clf = resumed.named_steps["classifier"]
    checkpoint = clf.callbacks[-1] if interrupt[0] == 2 else clf.pretrainer_.callbacks[-1]
    assert checkpoint.resumed_from_ == interrupt[1]
    # the fit's time counts the epochs run before the restart, not only the rest
    # (Stage 1 finished before a Stage 2 cut, so all of its epochs are restored)
    stage1 = clf.pretrainer_.history_
    restored = sum(row["dur"] for row in stage1[: interrupt[1] if interrupt[0] == 1 else None])
    if interrupt[0] == 2:
        restored += sum(row["dur"] for row in clf.history_[: interrupt[1]])
    assert resumed_seconds(resumed) == pytest.approx(restored) and restored > 0
    np.testing.assert_array_equal(resumed.predict_proba(X), expected)
    assert clf.n_epochs_ == n_epochs
