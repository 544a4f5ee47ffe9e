"""Progress lines (skeegvid.progress), torch threads and warning filters (skeegvid._runtime)."""

import io
import os
import pickle
import re
import subprocess
import sys
import warnings

import numpy as np
import pytest
import torch
from _data import planted_trials
from sklearn.base import clone
from skorch import NeuralNetClassifier
from skorch.callbacks import EarlyStopping

from skeegvid import EEGVIDClassifier, TLPPretrainer
from skeegvid._runtime import (
    KNOWN_HARMLESS_WARNINGS,
    TorchThreads,
    install_warning_filters,
    known_warnings_hidden,
    set_torch_threads,
)
from skeegvid.progress import EpochProgress, format_seconds

FAST = dict(window_size=64, latent_dim=16, batch_size=32, verbose=0)
SMALL_EEGVID = dict(emb_dim=16, n_layers=1, n_heads=2)
EPOCH_LINE = re.compile(
    r"^(?P<name>.+?)  epoch +(?P<epoch>\d+)/(?P<total>\d+)  train \d+\.\d{3}  valid \d+\.\d{3}"
    r".*  (?P<elapsed>[\d.]+ s) elapsed(, ~(?P<left>[\d.]+ s|\d+ min \d\d s) left)?$"
)


def _tiny_net(callbacks, max_epochs=3, **kwargs):
    torch.manual_seed(0)
    module = torch.nn.Sequential(torch.nn.Linear(4, 2))
    return NeuralNetClassifier(
        module,
        criterion=torch.nn.CrossEntropyLoss,
        max_epochs=max_epochs,
        lr=0.1,
        batch_size=16,
        callbacks=callbacks,
        verbose=0,
        **kwargs,
    )


def _tiny_data():
    rng = np.random.default_rng(0)
    X = rng.standard_normal((64, 4)).astype(np.float32)
    return X, (X[:, 0] > 0).astype(np.int64)


def test_one_line_per_epoch_with_elapsed_time_and_estimate():
    stream = io.StringIO()
    _tiny_net([EpochProgress("Stage 1", stream=stream)]).fit(*_tiny_data())
    lines = stream.getvalue().splitlines()
    assert lines[0].startswith("Stage 1  up to 3 epochs")
    epochs = [EPOCH_LINE.match(line) for line in lines[1:4]]
    assert all(epochs), lines
    assert [int(m["epoch"]) for m in epochs] == [1, 2, 3]
    assert {m["total"] for m in epochs} == {"3"}
    # An estimate while epochs remain, none after the last one.
    assert epochs[0]["left"] and epochs[1]["left"] and not epochs[2]["left"]
    assert lines[4].startswith("Stage 1  done, 3 epochs in ")
    assert len(lines) == 5


def test_early_stopping_is_announced_and_the_last_epoch_printed():
    stream = io.StringIO()
    net = _tiny_net(
        [
            EarlyStopping(monitor="train_loss", patience=1, threshold=10.0),
            EpochProgress("S", stream=stream),
        ],
        max_epochs=20,
    )
    net.fit(*_tiny_data())
    n_epochs = len(net.history)
    assert n_epochs < 20
    lines = stream.getvalue().splitlines()
    assert "early stopping may end it sooner: patience 1" in lines[0]
    epochs = [m for m in map(EPOCH_LINE.match, lines) if m]
    # skorch's EarlyStopping interrupts the epoch it stops at; it is printed anyway.
    assert [int(m["epoch"]) for m in epochs] == list(range(1, n_epochs + 1))
    assert f"stopped early after epoch {n_epochs}/20" in lines[-1]
    assert "best train loss at epoch" in lines[-1]  # what early stopping watched


def test_silent_when_asked_and_stdout_by_default(capsys):
    quiet = io.StringIO()
    _tiny_net([EpochProgress(stream=quiet, verbose=0)]).fit(*_tiny_data())
    assert quiet.getvalue() == ""
    assert capsys.readouterr().out == ""
    _tiny_net([EpochProgress("to stdout")], max_epochs=1).fit(*_tiny_data())
    assert "to stdout  epoch 1/1" in capsys.readouterr().out


def test_accuracies_are_printed_as_percent():
    stream = io.StringIO()
    keys = ("train_loss", "valid_loss", "valid_acc")
    _tiny_net([EpochProgress("S", keys=keys, stream=stream)], max_epochs=1).fit(*_tiny_data())
    assert re.search(r"valid acc \d+\.\d %", stream.getvalue())


def test_through_the_estimators_callbacks_and_clone_pickle(capsys):
    X, y = planted_trials(n_trials=24, n_windows=3, window=64)
    stage1 = TLPPretrainer(
        "eegvid",
        max_epochs=2,
        random_state=0,
        module_kwargs=SMALL_EEGVID,
        callbacks=[EpochProgress("Stage 1")],
        **FAST,
    )
    clf = EEGVIDClassifier(
        "eegvid",
        pretrain=stage1,
        max_epochs=2,
        random_state=0,
        module_kwargs=SMALL_EEGVID,
        callbacks=[EpochProgress("Stage 2", keys=("train_loss", "valid_loss", "valid_acc"))],
        **FAST,
    )
    assert clone(clf).get_params()["callbacks"][0].get_params() == {
        "name": "Stage 2",
        "keys": ("train_loss", "valid_loss", "valid_acc"),
        "stream": None,
        "verbose": 1,
    }
    clf.fit(X, y)
    out = capsys.readouterr().out
    assert re.search(r"^Stage 1  epoch 1/2  train .* left$", out, re.M), out
    assert re.search(r"^Stage 2  epoch 2/2  train .* valid acc .* elapsed$", out, re.M), out
    restored = pickle.loads(pickle.dumps(clf))
    np.testing.assert_array_equal(restored.predict(X), clf.predict(X))


def _fit_verbose(capsys, monkeypatch, *, tty: bool):
    """Stage 1 + Stage 2 at verbose=1, with stdout a terminal or not."""
    X, y = planted_trials(n_trials=24, n_windows=5, seed=1)
    monkeypatch.setattr(sys.stdout, "isatty", lambda: tty, raising=False)
    monkeypatch.delenv("NO_COLOR", raising=False)
    stage1 = TLPPretrainer("eegvid", module_kwargs=SMALL_EEGVID, max_epochs=3, **FAST)
    kw = {**FAST, "verbose": 1}
    EEGVIDClassifier(
        "eegvid", pretrain=stage1.set_params(verbose=1), max_epochs=3, random_state=0, **kw
    ).set_params(module_kwargs=SMALL_EEGVID).fit(X, y)
    return capsys.readouterr().out


def test_verbose_table_is_narrow_and_plain_when_piped(capsys, monkeypatch):
    out = _fit_verbose(capsys, monkeypatch, tty=False)
    assert "\033[" not in out and "\x1b" not in out, out
    lines = [line for line in out.splitlines() if line.strip()]
    headers = [line.split() for line in lines if line.split()[:1] == ["epoch"]]
    # Stage 1's table has its selection score; Stage 2's its accuracy; nothing else
    assert headers[0] == ["epoch", "train_loss", "valid_loss", "valid_selection", "dur"]
    assert headers[1] == ["epoch", "train_loss", "valid_loss", "valid_acc", "dur"]
    assert max(len(line) for line in lines) <= 80, out
    # without colour the best values are marked, and epoch 1 is always the best so far
    first_rows = [lines[i + 2] for i, line in enumerate(lines) if line.split()[:1] == ["epoch"]]
    assert all(row.split()[0] == "1" and row.count("*") >= 2 for row in first_rows), out


def test_verbose_table_is_coloured_on_a_terminal(capsys, monkeypatch):
    out = _fit_verbose(capsys, monkeypatch, tty=True)
    assert "\033[" in out and "*" not in out, out


@pytest.mark.parametrize(
    "seconds, text", [(0.04, "0.0 s"), (12.34, "12.3 s"), (125, "2 min 05 s"), (3725, "1 h 02 min")]
)
def test_format_seconds(seconds, text):
    assert format_seconds(seconds) == text


# ------------------------------------------------------------------ torch threads
def test_torch_threads_context_restores():
    before = torch.get_num_threads()
    with TorchThreads(1) as threads:
        assert torch.get_num_threads() == 1 == threads.n_threads_
    assert torch.get_num_threads() == before
    with TorchThreads(None) as threads:
        assert threads.n_threads_ == before
    assert set_torch_threads(None) == before
    with pytest.raises(ValueError, match=">= 1"):
        set_torch_threads(0)


# ------------------------------------------------------------------ warning filters
def test_filters_are_narrow_and_scoped():
    ours = {(message, module) for message, module, _ in KNOWN_HARMLESS_WARNINGS}

    def present():
        return {
            (f[1].pattern, f[3].pattern)
            for f in warnings.filters
            if f[0] == "ignore" and f[1] is not None and f[3] is not None
        }

    before = list(warnings.filters)
    with known_warnings_hidden():
        assert ours <= present()
        for _action, message, category, module, _ in warnings.filters:
            if message is not None and module is not None:
                if (message.pattern, module.pattern) in ours:
                    assert category is Warning  # message-specific, not a whole category
        # Idempotent: installing twice adds nothing.
        n_filters = len(warnings.filters)
        install_warning_filters()
        assert len(warnings.filters) == n_filters
    assert warnings.filters == before  # the caller's filters, restored


_NOISY = """
import braindecode.models as models
models.EEGNet(n_chans=4, n_outputs=2, n_times=256)
import wfdb
"""
_QUIET = """
from skeegvid.nn.backbone import build_backbone
build_backbone("EEGNetv4", n_chans=4, n_outputs=2, n_times=256)
import wfdb
"""
_KNOWN = ("Montage name 'standard_1020' is deprecated", "final_layer_with_constraint", "inplace")


def _stderr_of(code: str, tmp_path) -> str:
    env = dict(os.environ, OMP_NUM_THREADS="1", MPLCONFIGDIR=str(tmp_path), PYTHONWARNINGS="")
    result = subprocess.run(
        [sys.executable, "-W", "default", "-c", code],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
        check=True,
    )
    return result.stderr


def test_braindecode_through_skeegvid_prints_no_known_warning(tmp_path):
    # Without skeegvid's filters the known warnings do appear (else this test proves nothing).
    control = _stderr_of(_NOISY, tmp_path)
    if not all(text in control for text in _KNOWN):  # pragma: no cover - other library versions
        pytest.skip(f"this braindecode/MNE/pandas no longer warns: {control[-500:]}")
    quiet = _stderr_of(_QUIET, tmp_path)
    assert not any(text in quiet for text in _KNOWN), quiet


def test_importing_and_using_skeegvid_leaves_the_warning_filters_unchanged(tmp_path):
    """A library must not change its user's warning state (the filters are scoped)."""
    code = """
import warnings
# The libraries install their own filters when imported: take those first.
import torch, braindecode.models, moabb, mne, sklearn, skorch
before = list(warnings.filters)
import skeegvid, skeegvid.nn, skeegvid.nn.encoder, skeegvid.datasets, skeegvid.evaluation
assert warnings.filters == before, "import"
from skeegvid.nn.backbone import build_backbone
build_backbone("EEGNetv4", n_chans=4, n_outputs=2, n_times=256)
skeegvid.EEGNetv4, skeegvid.datasets.make_moabb_paradigm
assert warnings.filters == before, "use"
"""
    _stderr_of(code, tmp_path)


def test_a_first_import_inside_the_scope_keeps_the_filters_that_library_installs():
    before = list(warnings.filters)
    with known_warnings_hidden():
        warnings.filterwarnings("ignore", message="a library's own filter")
        theirs = warnings.filters[0]
    assert warnings.filters == [theirs, *before]
    warnings.filters.remove(theirs)
