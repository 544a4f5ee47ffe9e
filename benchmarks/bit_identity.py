"""Fixed-seed fit + predict of the estimators; save or compare their outputs bit for bit.

A refactor that claims "no behaviour change" runs this before and after::

    git stash; python benchmarks/bit_identity.py save /tmp/before.npz; git stash pop
    python benchmarks/bit_identity.py compare /tmp/before.npz

It fits EEGVIDClassifier (EEG-VID and EEGNet, with and without Stage 1, also on
ragged trials) and TLPPretrainer with fixed seeds on 1 torch thread, and
compares probabilities, window probabilities, embeddings and loss curves with
``np.array_equal``.
"""

import sys
import warnings
from pathlib import Path

import numpy as np
import torch

warnings.simplefilter("ignore")
torch.set_num_threads(1)
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from _data import planted_trials  # noqa: E402  (tests/ is put on the path above)

from skeegvid import EEGVIDClassifier, TLPPretrainer  # noqa: E402

X, y = planted_trials(n_trials=48, n_windows=4, window=64, seed=0)
Xt, yt = planted_trials(n_trials=16, n_windows=4, window=64, seed=1)
ragged = [x[:, : 64 * (2 + i % 3)] for i, x in enumerate(X)]
common = dict(window_size=64, latent_dim=16, batch_size=32, verbose=0, random_state=0, max_epochs=3)
small = dict(emb_dim=16, n_layers=1, n_heads=2)
out = {}
models = {
    "eegvid_tlp": EEGVIDClassifier("eegvid", module_kwargs=small, **common),
    "eegvid_plain": EEGVIDClassifier("eegvid", pretrain=False, module_kwargs=small, **common),
    "eegnet_tlp": EEGVIDClassifier("EEGNetv4", **common),
    "eegnet_plain": EEGVIDClassifier("EEGNetv4", pretrain=False, **common),
}
for name, est in models.items():
    est.fit(X, y)
    out[name + "_proba"] = est.predict_proba(Xt)
    out[name + "_proba_windows"] = est.predict_proba_windows(Xt)
    out[name + "_loss"] = np.array(est.history_[:, "train_loss"])
est = EEGVIDClassifier("EEGNetv4", **common).fit(ragged, y)
out["ragged_proba"] = est.predict_proba([x[:, :128] for x in Xt])
pre = TLPPretrainer("EEGNetv4", **common).fit(X, y)
out["pretrainer_transform"] = pre.transform(Xt)
out["pretrainer_loss"] = np.array(pre.history_[:, "train_loss"])
mode, path = sys.argv[1], sys.argv[2]
if mode == "save":
    np.savez(path, **out)
    print("saved", len(out), "arrays")
else:
    ref = np.load(path)
    bad = [k for k in ref.files if not np.array_equal(ref[k], out[k])]
    print(
        "compared", len(ref.files), "arrays;", "ALL BIT-IDENTICAL" if not bad else f"DIFFER: {bad}"
    )
    sys.exit(1 if bad else 0)
