"""Stage 1 epoch time relative to plain supervised training (target: ratio <= 2.0).

For each backbone (EEGNet, ShallowFBCSPNet, Deep4Net, EEGConformer) this
times one training epoch of :class:`skeegvid.TLPPretrainer` (online encoder,
EMA target encoder, intent branch, predictor) and one epoch of braindecode's
``EEGClassifier`` on the SAME windows with the SAME backbone (built by
:func:`skeegvid.nn.backbone.build_backbone`, so Deep4Net's shortened lengths
are identical), both with AdamW, batch 64 windows/contexts, no validation
split. The epoch time is skorch's ``dur``: the fastest epoch after the first
(which carries warm-up costs), over ``--repeats`` alternating measurements of
the two trainers; torch runs ``--threads`` threads (default 1: on a shared
CPU, OpenMP threads that wait for busy cores make epoch times swing tenfold).

Usage::

    python benchmarks/stage1_speed.py                 # 400 trials x 4 windows, 3 epochs
    python benchmarks/stage1_speed.py --smoke         # tiny, seconds
    python benchmarks/stage1_speed.py --n-trials 2000 --epochs 4 --device cuda

Writes ``benchmarks/results/stage1_speed.json`` and ``stage1_speed.md``
(``--out`` to change the folder).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
import warnings
from pathlib import Path

import numpy as np

BACKBONES = {
    "EEGNet": "EEGNetv4",
    "ShallowFBCSPNet": "shallow",
    "Deep4Net": "deep4",
    "EEGConformer": "conformer",
}
HERE = Path(__file__).resolve().parent


def _epoch_time(history) -> float:
    # The fastest epoch after the first (warm-up): on a shared machine, slower
    # epochs measure the neighbours, not the code.
    durs = [h["dur"] for h in history]
    return float(np.min(durs[1:] if len(durs) > 1 else durs))


def time_stage1(name, X, y, epochs, device, window_size, latent_dim=128) -> tuple[float, int]:
    from skeegvid import TLPPretrainer

    pre = TLPPretrainer(
        name,
        window_size=window_size,
        latent_dim=latent_dim,
        max_epochs=epochs,
        patience=None,
        val_ratio=0.0,
        batch_size=64,
        device=device,
        random_state=0,
        verbose=0,
    ).fit(X, y)
    return _epoch_time(pre.history_), len(pre.train_events_)


def time_supervised(name, X, y, epochs, device, window_size) -> float:
    import torch
    from braindecode import EEGClassifier

    from skeegvid.nn.backbone import build_backbone
    from skeegvid.windows import make_windows

    windows = make_windows(X, window_size)
    n_trials, n_win = windows.shape[:2]
    Xw = np.ascontiguousarray(windows.reshape(n_trials * n_win, X.shape[1], window_size))
    yw = np.repeat(y, n_win).astype(np.int64)
    torch.manual_seed(0)
    module = build_backbone(
        name,
        n_chans=X.shape[1],
        n_outputs=2,
        n_times=window_size,
        sfreq=None,
        chs_info=None,
        module_kwargs=None,
    )
    clf = EEGClassifier(
        module,
        optimizer=torch.optim.AdamW,
        lr=1e-4,
        batch_size=64,
        max_epochs=epochs,
        train_split=None,
        iterator_train__shuffle=True,
        device=device,
        verbose=0,
    )
    clf.fit(Xw.astype(np.float32), yw)
    return _epoch_time(clf.history_)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n-trials", type=int, default=400)
    parser.add_argument("--n-chans", type=int, default=3)
    parser.add_argument("--n-windows", type=int, default=4)
    parser.add_argument("--window-size", type=int, default=250)
    parser.add_argument("--epochs", type=int, default=3)
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--backbones", default=",".join(BACKBONES))
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--threads", type=int, default=1, help="torch threads (0: leave as is)")
    parser.add_argument("--smoke", action="store_true", help="tiny setting (seconds)")
    parser.add_argument("--latent-dim", type=int, default=128, help="Stage 1 latent width d")
    parser.add_argument("--out", default=str(HERE / "results"))
    args = parser.parse_args(argv)
    if args.smoke:
        args.n_trials, args.epochs, args.repeats = 40, 2, 1
    warnings.filterwarnings("ignore")

    rng = np.random.default_rng(0)
    n_times = args.n_windows * args.window_size
    X = rng.standard_normal((args.n_trials, args.n_chans, n_times)).astype(np.float32)
    y = rng.integers(0, 2, args.n_trials)

    import torch

    if args.threads:
        torch.set_num_threads(args.threads)
    rows = []
    for label in args.backbones.split(","):
        name = BACKBONES[label]
        t0 = time.perf_counter()
        s1s, sups = [], []
        for _ in range(max(1, args.repeats)):
            s1s.append(
                time_stage1(
                    name, X, y, args.epochs, args.device, args.window_size, args.latent_dim
                )[0]
            )
            sups.append(time_supervised(name, X, y, args.epochs, args.device, args.window_size))
        s1, sup = min(s1s), min(sups)
        rows.append(
            {"backbone": label, "stage1_epoch_s": s1, "supervised_epoch_s": sup, "ratio": s1 / sup}
        )
        print(
            f"{label}: Stage 1 {s1:.3f} s/epoch, EEGClassifier {sup:.3f} s/epoch, "
            f"ratio {s1 / sup:.2f} ({time.perf_counter() - t0:.0f} s)",
            flush=True,
        )

    setting = {
        "n_trials": args.n_trials,
        "n_chans": args.n_chans,
        "n_windows": args.n_windows,
        "window_size": args.window_size,
        "epochs": args.epochs,
        "device": args.device,
        "n_windows_total": args.n_trials * args.n_windows,
        "batch_size": 64,
        "latent_dim": args.latent_dim,
        "torch_threads": torch.get_num_threads(),
    }
    machine = {
        "platform": platform.platform(),
        "cpu_count": os.cpu_count(),
        "torch": torch.__version__,
        "cuda": torch.cuda.get_device_name(0) if torch.cuda.is_available() else None,
    }
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    suffix = ("_smoke" if args.smoke else "") + (
        f"_d{args.latent_dim}" if args.latent_dim != 128 else ""
    )
    payload = {
        "command": " ".join(["python", "benchmarks/stage1_speed.py", *sys.argv[1:]]),
        "setting": setting,
        "machine": machine,
        "target_ratio": 2.0,
        "results": rows,
    }
    (out / f"stage1_speed{suffix}.json").write_text(json.dumps(payload, indent=1))
    lines = [
        "# Stage 1 epoch time / supervised epoch time",
        "",
        f"Command: `{payload['command']}`  ",
        f"Machine: {machine}  ",
        f"Setting: {setting}",
        "",
        "| backbone | Stage 1 s/epoch | EEGClassifier s/epoch | ratio (target <= 2.0) |",
        "|---|---|---|---|",
    ]
    lines += [
        f"| {r['backbone']} | {r['stage1_epoch_s']:.3f} | {r['supervised_epoch_s']:.3f} | "
        f"{r['ratio']:.2f} |"
        for r in rows
    ]
    (out / f"stage1_speed{suffix}.md").write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
