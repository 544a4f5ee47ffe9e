"""EEG-VID's trial decision with and without each window's history, pooled BCI IV-2b.

EEG-VID decides a window from it and the ``K - 1`` windows before it, so the
windows of one trial share most of their input and their mean corrects few
errors (EEGNet's trial decision adds about 7 points to its window decision,
EEG-VID's 2 to 4). This script measures the other way to make a trial decision
from the same fitted model: decode every window *independently* (its history
is the window itself, the padding the first window of every trial is trained
with) and average those log-probabilities. ``both`` averages the two.

Each row fits the ablation's Pipeline (:func:`eegvid_ablation_2b.build`: the
benchmark's estimator with an option set, checkpointed every epoch) on the
training sessions and records the rules on the VALIDATION trials (the events the
fit held out; choose on these) and, apart, on the evaluation sessions::

    python benchmarks/eegvid_trial_context_2b.py --options target_norm --arms yes --seeds 0 1 2
    python benchmarks/eegvid_trial_context_2b.py --options paper --arms no --seeds 0

Writes ``<out>/eegvid_trial_context_2b.{json,md}``; a rerun skips the rows done.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import shutil
import sys
import time
import warnings
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
CONTEXTS = ("history", "independent", "both")
RULES = ("trial", "vote", "last")


def _ablation():
    """benchmarks/eegvid_ablation_2b.py as a module (benchmarks/ is not a package)."""
    spec = importlib.util.spec_from_file_location(
        "eegvid_ablation_2b", HERE / "eegvid_ablation_2b.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def context_log_proba(clf, Xt) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Window log-probabilities of a fitted EEGVIDClassifier under each context.

    Parameters
    ----------
    clf : EEGVIDClassifier
        Fitted.
    Xt : ndarray of shape (n_trials, n_chans, n_times)
        Trials after the Pipeline's preprocessing.

    Returns
    -------
    log_proba : dict
        ``"history"`` (the model's own decisions: a window and the ones before
        it), ``"independent"`` (every window alone: each is its own event, so its
        history repeats it) and ``"both"`` (their mean); windows in trial order.
    counts : ndarray of shape (n_trials,)
        Windows per trial.
    """
    from scipy.special import log_softmax

    from skeegvid.windows import to_windows

    history = clf.decision_function_windows(Xt)
    # every window as a trial of its own: its history is then itself alone
    alone, counts = to_windows(np.asarray(Xt, dtype=np.float32), clf.window_size_)
    independent = clf.decision_function_windows(alone)
    out = {
        "history": log_softmax(history.astype(np.float64), axis=1),
        "independent": log_softmax(independent.astype(np.float64), axis=1),
    }
    out["both"] = 0.5 * (out["history"] + out["independent"])
    return out, counts


def context_rules(clf, Xt, y) -> dict[str, float]:
    """Window accuracy and each trial rule's accuracy under each context.

    Keys ``"<context>_window"`` and ``"<context>_<rule>"``, plus
    ``"<context>_by_position"``: window accuracy at each position in the trial.
    """
    from skeegvid.decisions import aggregate_windows

    log_proba, counts = context_log_proba(clf, Xt)
    y = np.asarray(y)
    y_windows = np.repeat(y, counts)
    position = np.concatenate([np.arange(c) for c in counts])
    out = {}
    for context, logp in log_proba.items():
        hit = clf.classes_[logp.argmax(1)] == y_windows
        out[f"{context}_window"] = float(hit.mean())
        out[f"{context}_by_position"] = [float(hit[position == p].mean())
                                         for p in range(int(counts.max()))]  # fmt: skip
        for rule in RULES:
            trial = aggregate_windows(logp, counts, rule).argmax(1)
            out[f"{context}_{rule}"] = float(np.mean(clf.classes_[trial] == y))
    return out


def _pct(value) -> str:
    return "–" if value is None else f"{100 * value:.1f}"


def _table(rows: list[dict], split: str) -> list[str]:
    header = "| options | arm | seed | S2 kept / run "
    header += "".join(f"| {c} window | {c} trial " for c in CONTEXTS)
    lines = [header + "| Δ trial (independent − history) |"]
    lines.append("|---|---|---|---" + "|---" * (2 * len(CONTEXTS) + 1) + "|")
    for r in rows:
        res = r[split]
        cells = "".join(
            f"| {_pct(res[f'{c}_window'])} | {_pct(res[f'{c}_trial'])} " for c in CONTEXTS
        )
        delta = 100 * (res["independent_trial"] - res["history_trial"])
        kept = f"{r['s2_kept']} / {r['s2_run']}"
        lines.append(
            f"| {r['options']} | {r['arm']} | {r['seed']} | {kept} {cells}| {delta:+.1f} |"
        )
    lines += ["", "Window accuracy by position in the trial (history → independent), %:", ""]
    for r in rows:
        res = r[split]
        positions = zip(res["history_by_position"], res["independent_by_position"])
        pairs = ", ".join(f"{_pct(h)} → {_pct(i)}" for h, i in positions)
        lines.append(f"- {r['options']} {r['arm']} seed {r['seed']}: {pairs}")
    return lines + [""]


def markdown(rows: list[dict], command: str) -> str:
    """Validation table (to choose), then the evaluation sessions (to report)."""
    lines = [
        "# EEG-VID trial decisions with and without history, pooled BCI IV-2b",
        "",
        f"Command (last run): `{command}`",
        "",
        "Contexts: `history` (the model's own: a window and the 3 before it), "
        "`independent` (each window alone), `both` (their mean log-probability). "
        "Trial rules: mean log-probability (`trial`, the default), vote, last window.",
        "",
    ]
    lines += ["## Validation trials (choose on this)", ""] + _table(rows, "valid")
    lines += ["## Evaluation sessions (recorded for the final report)", ""] + _table(rows, "test")
    return "\n".join(lines)


def main(argv=None) -> Path:
    import torch

    from skeegvid.datasets import BCIIV2bLocal
    from skeegvid.evaluation.data import load_dataset, split_sessions

    ablation = _ablation()
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--options", nargs="+", default=["target_norm"],
                        choices=ablation.OPTION_SETS)  # fmt: skip
    parser.add_argument("--arms", nargs="+", default=["yes"], choices=["yes", "no"])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--budget", default="cpu")
    parser.add_argument("--data", default=None, help="BCI IV-2b folder (default: SKEEGVID_DATA)")
    parser.add_argument("--out", default="benchmarks/results")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)  # as the ablation's rows it is compared with
    warnings.filterwarnings("ignore", category=FutureWarning)
    command = "python benchmarks/eegvid_trial_context_2b.py " + " ".join(
        sys.argv[1:] if argv is None else argv
    )
    stem = Path(args.out) / "eegvid_trial_context_2b"
    stem.parent.mkdir(parents=True, exist_ok=True)
    path = stem.with_suffix(".json")
    rows = json.loads(path.read_text())["rows"] if path.exists() else []

    def key(options, arm, seed):
        return json.dumps([options, arm, seed, args.budget])

    done = {key(r["options"], r["arm"], r["seed"]) for r in rows}
    todo = [(o, a, s) for s in args.seeds for o in args.options for a in args.arms
            if key(o, a, s) not in done]  # fmt: skip
    print(f"{len(todo)} rows to run ({len(done)} in {path})", flush=True)
    if todo:
        dataset = BCIIV2bLocal(path=args.data)
        X, y, metadata, _ = load_dataset(dataset, subjects=None)
        train = split_sessions(metadata, dataset)
        y = np.asarray(y)
    for options, arm, seed in todo:
        folder = ablation.checkpoint_folder(args.out, stem.name, key(options, arm, seed))
        print(f"-- {options} arm={arm} seed={seed}", flush=True)
        est = ablation.build(options, arm, seed, args.budget, None, "cpu", folder)
        start = time.perf_counter()
        est.fit(X[train], y[train])
        clf, prep = est[-1], est[:-1]
        val = np.asarray(clf.val_events_)
        X_fit, y_fit = X[train], y[train]
        row = {"options": options, "arm": arm, "seed": seed, "budget": args.budget,
               "fit_s": time.perf_counter() - start,
               "s2_kept": clf.selected_epoch_, "s2_run": clf.n_epochs_,
               "valid": context_rules(clf, prep.transform(X_fit[val]), y_fit[val]),
               "test": context_rules(clf, prep.transform(X[~train]), y[~train])}  # fmt: skip
        rows.append(row)
        path.write_text(json.dumps({"command": command, "rows": rows}, indent=1))
        stem.with_suffix(".md").write_text(markdown(rows, command))
        shutil.rmtree(folder, ignore_errors=True)  # the row is written: its fit is done
    if rows:
        stem.with_suffix(".md").write_text(markdown(rows, command))
    return stem


if __name__ == "__main__":
    main()
