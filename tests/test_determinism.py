"""Same random_state, same data: identical predictions, in one process and across processes."""

import hashlib
import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
import torch
from _data import planted_trials

from skeegvid import EEGVIDClassifier

FAST = dict(window_size=64, latent_dim=16, batch_size=32, verbose=0, max_epochs=2)
MODULES = {"EEGNetv4": None, "eegvid": dict(emb_dim=16, n_layers=1, n_heads=2, pool=8)}

# A small seeded fit in a fresh interpreter; prints the hash of predict_proba.
# Float sums depend on the thread count, so the child runs at the parent's.
SCRIPT = """
import hashlib, sys, warnings
warnings.simplefilter("ignore")
import numpy as np
import torch
torch.set_num_threads(int(sys.argv[1]))
from _data import planted_trials
from skeegvid import EEGVIDClassifier
X, y = planted_trials(n_trials=12, n_windows=3, seed=0)
clf = EEGVIDClassifier("EEGNetv4", random_state=3, window_size=64, latent_dim=16,
                       batch_size=32, verbose=0, max_epochs=2).fit(X, y)
print(hashlib.sha256(np.ascontiguousarray(clf.predict_proba(X)).tobytes()).hexdigest())
"""


def _fit(module, seed, X, y):
    params = dict(FAST, max_epochs=1) if module == "eegvid" else FAST
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return EEGVIDClassifier(
            module, module_kwargs=MODULES[module], random_state=seed, **params
        ).fit(X, y)


def _hash(arr) -> str:
    return hashlib.sha256(np.ascontiguousarray(arr).tobytes()).hexdigest()


@pytest.mark.parametrize("module", list(MODULES))
def test_same_seed_same_predictions_in_process(module):
    X, y = planted_trials(n_trials=12, n_windows=3, seed=0)
    a, b = _fit(module, 3, X, y), _fit(module, 3, X, y)
    np.testing.assert_array_equal(a.predict_proba(X), b.predict_proba(X))
    np.testing.assert_array_equal(a.train_events_, b.train_events_)
    assert a.history_[:, "train_loss"] == b.history_[:, "train_loss"]
    if module == "EEGNetv4":  # the guard can fail: another seed gives other weights
        c = _fit(module, 4, X, y)
        assert not np.array_equal(a.predict_proba(X), c.predict_proba(X))


def test_fit_leaves_global_rngs_alone():
    X, y = planted_trials(n_trials=12, n_windows=3, seed=0)
    np.random.seed(123)
    torch.manual_seed(123)
    np_before, torch_before = np.random.get_state()[1].copy(), torch.get_rng_state()
    _fit("EEGNetv4", 3, X, y)
    np.testing.assert_array_equal(np.random.get_state()[1], np_before)
    assert torch.equal(torch.get_rng_state(), torch_before)


def test_same_seed_same_predictions_across_processes():
    tests_dir = Path(__file__).parent
    threads = torch.get_num_threads()
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(tests_dir), env.get("PYTHONPATH", "")])
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", SCRIPT, str(threads)],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
        )
        for _ in range(2)
    ]
    hashes = []
    for proc in procs:
        out, err = proc.communicate(timeout=240)
        assert proc.returncode == 0, err.decode()[-2000:]
        hashes.append(out.decode().strip().splitlines()[-1])
    X, y = planted_trials(n_trials=12, n_windows=3, seed=0)
    here = _hash(_fit("EEGNetv4", 3, X, y).predict_proba(X))
    assert hashes[0] == hashes[1] == here
