"""Regularisation ablation of EEG-VID on pooled BCI IV-2b, judged on the validation split.

For each option set (:data:`OPTION_SETS`), seed and arm (with Stage 1, ``yes``;
without, ``no``), fits the benchmark's Pipeline
(:func:`skeegvid.evaluation.grid.make_estimator`, the budget's epochs, patience
and learning rates) on the training sessions (01T–03T) of ``--subjects`` and
records, per stage, the VALIDATION-split curves (the events each estimator holds
out of the training sessions) and the restored epoch. The choice of settings is
made on those columns only. The evaluation sessions' window and trial accuracy
are recorded in a separate table, for the final report, never to choose.

Option sets that change Stage 1 only (intent dropout, the Stage 1 selection
rule) or the pretrained parts only (their fine-tuning rate) leave the ``no``
arm unchanged: their ``no`` rows are not run (the ``paper`` row is that arm).
Rows are keyed by option set, arm, seed, budget, subjects and epoch cap; a
rerun skips the rows already in the JSON file, and ``--force`` reruns them. Each
stage of a row checkpoints every epoch under ``<out>/checkpoints/<name>/`` (the
benchmark's :class:`~skeegvid.callbacks.TrainingCheckpoint`), so a run stopped
mid-fit continues that fit from its last epoch; the folder goes once the row is
written::

    python benchmarks/eegvid_ablation_2b.py --budget cpu --seeds 0 1 2 \\
        --options paper intent_drop smooth select_cls select_rise decoder_drop augment

Writes ``<out>/<name>.{json,md}`` (default ``benchmarks/results/eegvid_ablation_2b``).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import shutil
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import torch

#: Option sets. Keys: ``stage1`` / ``stage2`` (estimator parameters of the
#: TLPPretrainer / EEGVIDClassifier), ``stage1_criterion`` / ``stage2_criterion``
#: (criterion options, applied with skeegvid.callbacks.CriterionOptions),
#: ``module_kwargs`` (the EEG-VID encoder, both stages) and ``augment``
#: (braindecode transforms as (name, kwargs), both stages' training batches).
OPTION_SETS: dict[str, dict] = {
    "paper": {},
    # the intent branch: more dropout in its Transformer, and before its aux head
    "intent_drop": {"stage1": {"intent_kwargs": {"dropout": 0.3, "aux_dropout": 0.5}}},
    "smooth": {
        "stage1_criterion": {"label_smoothing": 0.2},
        "stage2_criterion": {"label_smoothing": 0.1},
    },
    # Stage 1 checkpoint rules that see the validation CE
    "select_cls": {"stage1_criterion": {"selection_cls_weight": 1.0}},
    "select_rise": {"stage1_criterion": {"selection_cls_rise": 10.0}},
    # the encoder's dropout (Transformer and fusion) and the decoder's
    "decoder_drop": {"module_kwargs": {"dropout": 0.3}, "stage2": {"decoder_dropout": 0.5}},
    # stronger AdamW weight decay, both stages (the method's is 1e-4)
    "weight_decay": {"stage1": {"weight_decay": 0.05}, "stage2": {"weight_decay": 0.05}},
    # a smaller encoder and latent: 0.31 M parameters instead of 1.05 M on 3 channels
    "compact": {
        "module_kwargs": {"emb_dim": 32, "n_layers": 1},
        "stage1": {"latent_dim": 64},
        "stage2": {"latent_dim": 64},
    },
    # the paper's learning rates (3e-4 / 1e-4) under the budget's epoch caps
    "paper_lr": {"stage1": {"lr": 3e-4}, "stage2": {"lr": 1e-4}},
    # the paper's rates with the intent head held back: its dropout up, and a
    # Stage 1 checkpoint rule that weighs its validation CE fully (at these rates
    # it memorises the labels; its plain arm is paper_lr's, so run it with --arms yes)
    "paper_lr_intent": {
        "stage1": {"lr": 3e-4, "intent_kwargs": {"dropout": 0.3, "aux_dropout": 0.5}},
        "stage2": {"lr": 1e-4},
        "stage1_criterion": {"selection_cls_weight": 1.0},
    },
    # Stage 2 starts the intent branch afresh: the encoder (and predictor) transfer,
    # the Stage 1 intent head that memorised the training labels does not
    "reset_intent": {"stage2": {"reset_parts": ["intent"]}},
    # no weak label guidance in Stage 1 (lambda_cls = 0): nothing there to memorise
    "lambda0": {"stage1": {"lambda_cls": 0.0}},
    # (its plain arm is paper_lr's: run it with --arms yes)
    "paper_lr_reset": {"stage1": {"lr": 3e-4}, "stage2": {"lr": 1e-4, "reset_parts": ["intent"]}},
    # no keep term in Stage 2: after Stage 1 the raw latents' scale has grown (the
    # latent MSE 0.08 -> 16 by the kept epoch, their nMSE ~1), so 0.03 * L_keep
    # outweighs the CE (its plain arm has no keep term: run it with --arms yes)
    "keep0": {"stage2": {"lambda_keep": 0.0}},
    # the EMA targets layer-normalised (as I-JEPA does): the latents' scale cannot drift,
    # and Stage 2's keep term compares normalised latents too (Stage 1 only: --arms yes)
    "target_norm": {"stage1": {"target_norm": "layer"}},
    # discriminative fine-tuning: the Stage 1 stack at a tenth of Stage 2's rate
    "finetune_lr": {"stage2": {"pretrained_lr_scale": 0.1}},
    "augment": {
        "augment": [
            ["FTSurrogate", {"probability": 0.5, "phase_noise_magnitude": 0.5}],
            ["ChannelsDropout", {"probability": 0.5, "p_drop": 0.2}],
            ["SmoothTimeMask", {"probability": 0.5, "mask_len_samples": 50}],
        ]
    },
    # target_norm with the augmentations that keep every channel: dropping one of
    # 2b's three removes the C3/C4 contrast its classes live in (the augment set
    # above diverged); both stages' training batches (--arms yes: its plain arm
    # would be augmented too, and EEGNet plain is the bar)
    "target_norm_augment": {
        "stage1": {"target_norm": "layer"},
        "augment": [
            ["FTSurrogate", {"probability": 0.5, "phase_noise_magnitude": 0.5}],
            ["SmoothTimeMask", {"probability": 0.5, "mask_len_samples": 50}],
        ],
    },
    # Stage 2 trains half its contexts on their window alone, without Stage 1 too
    # (--arms no: how much of target_norm_history_drop's gain needs Stage 1)
    "history_drop": {"stage2": {"history_dropout": 0.5}},
    # target_norm, and Stage 2 trains half its contexts on their window alone: a trial's
    # windows then decide less alike, so their mean corrects more (--arms yes)
    "target_norm_history_drop": {
        "stage1": {"target_norm": "layer"},
        "stage2": {"history_dropout": 0.5},
    },
    # target_norm_history_drop with a Stage 2 regulariser on top (Stage 2 only, so
    # Stage 1 is target_norm's own: --arms yes)
    "target_norm_history_drop_decoder_drop": {
        "stage1": {"target_norm": "layer"},
        "stage2": {"history_dropout": 0.5, "decoder_dropout": 0.5},
    },
    "target_norm_history_drop_smooth": {
        "stage1": {"target_norm": "layer"},
        "stage2": {"history_dropout": 0.5},
        "stage2_criterion": {"label_smoothing": 0.1},
    },
    # target_norm with the Stage 1 checkpoint rule that weighs the weak-label CE fully
    "target_norm_select_cls": {
        "stage1": {"target_norm": "layer"},
        "stage1_criterion": {"selection_cls_weight": 1.0},
    },
}
STAGE1_KEYS = ["valid_loss", "valid_selection", "train_cls", "valid_cls", "valid_aux_acc",
               "valid_latent_nmse"]  # fmt: skip
STAGE2_KEYS = ["train_ce", "valid_ce", "train_acc", "valid_acc", "train_keep"]
STAGE2_OPTIONS = ("stage2", "stage2_criterion", "module_kwargs", "augment")
#: Stage 2 parameters that act on the pretrained parts only (no effect without Stage 1).
TLP_ONLY_PARAMS = ("pretrained_lr_scale", "reset_parts", "lambda_keep")


def changes_plain(name: str) -> bool:
    """Whether option set ``name`` changes the arm without Stage 1 at all."""
    options = OPTION_SETS[name]
    stage2 = {k for k in options.get("stage2", {}) if k not in TLP_ONLY_PARAMS}
    return bool(stage2) or any(k in options for k in STAGE2_OPTIONS if k != "stage2")


def _curves(history, keys) -> dict[str, list[float | None]]:
    present = [k for k in keys if k in history[0]]
    return {k: [None if r.get(k) is None else float(r[k]) for r in history] for k in present}


def _transforms(specs, seed: int) -> list:
    """``(name, kwargs)`` pairs of braindecode transforms, each seeded by the row's seed."""
    return [(name, {**kwargs, "random_state": seed}) for name, kwargs in specs]


def _callbacks(options: dict, stage: str, seed: int, checkpoint_dir=None) -> list:
    """The option set's callbacks of ``stage``, then its checkpoint (with a folder)."""
    from skeegvid.callbacks import CriterionOptions
    from skeegvid.evaluation.grid import _checkpoints  # the benchmark's own, one per stage
    from skeegvid.nn.augment import AugmentBatches

    out = []
    if options.get(f"{stage}_criterion"):
        out.append(CriterionOptions(**options[f"{stage}_criterion"]))
    if options.get("augment"):
        out.append(AugmentBatches(_transforms(options["augment"], seed)))
    return out + _checkpoints(checkpoint_dir, stage)


def build(name: str, arm: str, seed: int, budget: str, max_epochs: int | None, device: str = "cpu",
          checkpoint_dir=None):  # fmt: skip
    """The Pipeline of one row: the benchmark's, with the option set applied.

    With ``checkpoint_dir``, each stage saves its training state every epoch in
    ``<checkpoint_dir>/stage1`` or ``/stage2``, and a refit resumes from it.
    """
    from skeegvid.evaluation.grid import make_estimator

    options = OPTION_SETS[name]
    pipe = make_estimator(
        "eegvid",
        pretrain=arm == "yes",
        seed=seed,
        sfreq=250.0,
        budget=budget,
        max_epochs=max_epochs,
        device=device,
    )
    params = {f"classifier__{k}": v for k, v in options.get("stage2", {}).items()}
    params["classifier__callbacks"] = _callbacks(options, "stage2", seed, checkpoint_dir) or None
    if options.get("module_kwargs"):
        params["classifier__module_kwargs"] = options["module_kwargs"]
    if arm == "yes":
        pre = "classifier__pretrain__"
        params.update({pre + k: v for k, v in options.get("stage1", {}).items()})
        params[pre + "callbacks"] = _callbacks(options, "stage1", seed, checkpoint_dir) or None
        if options.get("module_kwargs"):
            params[pre + "module_kwargs"] = options["module_kwargs"]
    return pipe.set_params(**params)


def rule_accuracies(clf, Xt, y) -> dict[str, float]:
    """Trial accuracy of each trial rule (``decision``) from one run of the model.

    Parameters
    ----------
    clf : EEGVIDClassifier
        Fitted.
    Xt : ndarray
        Trials after the Pipeline's preprocessing.
    y : ndarray
        Their labels.
    """
    from scipy.special import log_softmax

    from skeegvid.decisions import DECISIONS, aggregate_windows

    logp = log_softmax(clf.decision_function_windows(Xt), axis=1)
    counts = np.bincount(clf.window_trial_index(Xt), minlength=len(Xt))  # no second run
    return {
        rule: float(np.mean(clf.classes_[aggregate_windows(logp, counts, rule).argmax(1)] == y))
        for rule in DECISIONS
    }


def _seconds(value) -> str:
    # None: a row whose time is not known (resumed before restarts were timed)
    return "–" if value is None else f"{value:.0f}"


def _at(curves: dict, key: str, epoch: int):
    values = curves.get(key)
    return None if not values else values[epoch - 1]


def run_row(name, arm, seed, args, X, y, train, checkpoint_dir=None) -> dict:
    """Fit one row; return its record (validation curves first, test accuracy apart)."""
    from skeegvid.evaluation.fitting import resumed_seconds

    est = build(name, arm, seed, args.budget, args.max_epochs, args.device, checkpoint_dir)
    start = time.perf_counter()
    est.fit(X[train], y[train])
    fit_time = time.perf_counter() - start + resumed_seconds(est)  # whole fit, if resumed
    clf = est[-1]
    s2 = {"n_epochs": clf.n_epochs_, "selected_epoch": clf.selected_epoch_}
    s2["curves"] = _curves(clf.history_, STAGE2_KEYS)
    row = {"options": name, "settings": OPTION_SETS[name], "arm": arm, "seed": seed,
           "budget": args.budget, "subjects": args.subjects or "all",
           "max_epochs": args.max_epochs, "device": args.device, "fit_time_s": fit_time,
           "stage2": s2}  # fmt: skip
    row["valid_acc"] = _at(s2["curves"], "valid_acc", s2["selected_epoch"])
    row["valid_ce"] = _at(s2["curves"], "valid_ce", s2["selected_epoch"])
    if clf.pretrainer_ is not None:
        pre = clf.pretrainer_
        s1 = {"n_epochs": pre.n_epochs_, "selected_epoch": pre.selected_epoch_}
        s1["curves"] = _curves(pre.history_, STAGE1_KEYS)
        row["stage1"] = s1
    # the trial rules, on the validation trials (the events the fit held out)
    X_fit, y_fit = X[train], np.asarray(y[train])
    val = np.asarray(clf.val_events_)
    row["valid_trial_rules"] = rule_accuracies(clf, est[:-1].transform(X_fit[val]), y_fit[val])
    # recorded for the final numbers only: never read to choose an option set
    X_test = est[:-1].transform(X[~train])
    trial_pred, window_pred, window_trial = clf.predict_with_windows(X_test)
    y_test = np.asarray(y[~train])
    row["test_trial_rules"] = rule_accuracies(clf, X_test, y_test)
    row["test_window_accuracy"] = float(np.mean(window_pred == y_test[window_trial]))
    row["test_trial_accuracy"] = float(np.mean(trial_pred == y_test))
    return row


def _key(row_or_args, name=None, arm=None, seed=None) -> str:
    if name is None:
        r = row_or_args
        return json.dumps([r["options"], r["arm"], r["seed"], r["budget"], r["subjects"],
                           r["max_epochs"]])  # fmt: skip
    a = row_or_args
    return json.dumps([name, arm, seed, a.budget, a.subjects or "all", a.max_epochs])


def checkpoint_folder(out: Path, name: str, key: str) -> Path:
    """Where row ``key`` of results ``name`` keeps its checkpoints while it runs."""
    return Path(out) / "checkpoints" / name / hashlib.sha1(key.encode()).hexdigest()[:12]


def _fmt(value, pct=False) -> str:
    if value is None:
        return "–"
    return f"{100 * value:.1f}" if pct else f"{value:.3f}"


def _rules(row: dict, split: str) -> str:
    rules = row.get(f"{split}_trial_rules") or {}
    return " | ".join(_fmt(rules.get(rule), True) for rule in ("trial", "vote", "last"))


def markdown(rows: list[dict], command: str, note: str = "") -> str:
    """The ablation tables: validation (to choose), then the evaluation sessions (to report)."""
    lines = ["# EEG-VID regularisation ablation, pooled BCI IV-2b", ""]
    if note:
        lines += [note, ""]
    commands = list(dict.fromkeys(r["command"] for r in rows if r.get("command")))
    if not commands or any(not r.get("command") for r in rows):
        commands.append(command)  # rows from before each row kept its own command
    label = "Command" if len(commands) == 1 else "Commands (each ran some of the rows)"
    lines += [f"{label}:", ""] + [f"- `{c}`" for c in commands] + [""]
    for field in ("budget", "subjects", "max_epochs", "device"):
        values = sorted({json.dumps(r.get(field)) for r in rows})
        lines.append(f"- {field}: {', '.join(values)}")
    lines += ["", "Option sets:", ""]
    for name in dict.fromkeys(r["options"] for r in rows):
        lines.append(f"- `{name}`: `{json.dumps(OPTION_SETS.get(name, {}))}`")
    lines += [
        "",
        "## Validation split (choose on this)",
        "",
        "Stage 1 `valid_cls`: first epoch → restored epoch. Stage 2 valid CE and window "
        "accuracy at its restored epoch; Δ acc is against `paper` at the same arm and seed.",
        "",
        "| options | arm | seed | S1 restored / run | S1 valid cls | S2 restored / run "
        "| S2 valid CE | S2 valid acc % | Δ acc vs paper | fit s |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    base = {(r["arm"], r["seed"], r["budget"]): r for r in rows if r["options"] == "paper"}
    for r in rows:
        s1 = r.get("stage1")
        if s1:
            cls = s1["curves"].get("valid_cls") or [None]
            s1_txt = f"{s1['selected_epoch']} / {s1['n_epochs']}"
            cls_txt = f"{_fmt(cls[0])} → {_fmt(cls[s1['selected_epoch'] - 1])}"
        else:
            s1_txt = cls_txt = "–"
        ref = base.get((r["arm"], r["seed"], r["budget"]))
        delta = None if ref is None or r["valid_acc"] is None else r["valid_acc"] - ref["valid_acc"]
        s2 = r["stage2"]
        lines.append(
            f"| {r['options']} | {r['arm']} | {r['seed']} | {s1_txt} | {cls_txt} "
            f"| {s2['selected_epoch']} / {s2['n_epochs']} | {_fmt(r['valid_ce'])} "
            f"| {_fmt(r['valid_acc'], True)} | {_fmt(delta, True)} | {_seconds(r['fit_time_s'])} |"
        )
    lines += [
        "",
        "Trial rules on the validation trials (`decision`: mean log-probability, "
        "majority vote, last window), trial accuracy %:",
        "",
        "| options | arm | seed | trial | vote | last |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(f"| {r['options']} | {r['arm']} | {r['seed']} | {_rules(r, 'valid')} |")
    lines += [
        "",
        "## Evaluation sessions (recorded for the final report; not for choosing)",
        "",
        "| options | arm | seed | window % | trial % | trial, vote, last % |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['options']} | {r['arm']} | {r['seed']} | "
            f"{_fmt(r['test_window_accuracy'], True)} | {_fmt(r['test_trial_accuracy'], True)} "
            f"| {_rules(r, 'test').replace(' | ', ', ')} |"
        )
    return "\n".join(lines) + "\n"


def plot(rows: list[dict], path: Path) -> None:
    """Validation accuracy per option set and arm; Stage 1's validation CE curves."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(dict.fromkeys(r["options"] for r in rows))
    fig, (ax_acc, ax_cls) = plt.subplots(1, 2, figsize=(11, 4))
    for offset, arm, color in [(-0.15, "yes", "tab:blue"), (0.15, "no", "tab:gray")]:
        for r in rows:
            if r["arm"] == arm and r["valid_acc"] is not None:
                ax_acc.plot(names.index(r["options"]) + offset, 100 * r["valid_acc"], "o",
                            color=color, label=f"with Stage 1 ({arm})" if arm == "yes"
                            else "without (no)")  # fmt: skip
    handles, labels = ax_acc.get_legend_handles_labels()
    unique = dict(zip(labels, handles))  # one entry per arm
    ax_acc.legend(unique.values(), unique.keys(), frameon=False)
    ax_acc.set_xticks(range(len(names)), names, rotation=35, ha="right")
    ax_acc.set_xlim(-0.5, len(names) - 0.5)
    ax_acc.set_ylabel("Stage 2 validation window accuracy (%)")
    ax_acc.set_title("Restored epoch, each dot a seed")
    for r in rows:
        stage1 = r.get("stage1") or {}
        curve = stage1.get("curves", {}).get("valid_cls")
        if curve:
            (line,) = ax_cls.plot(
                range(1, len(curve) + 1), curve, label=f"{r['options']} s{r['seed']}"
            )
            kept = stage1["selected_epoch"]
            ax_cls.plot(kept, curve[kept - 1], "o", color=line.get_color())  # the kept epoch
    ax_cls.axhline(np.log(2), color="k", lw=0.8, ls=":")
    ax_cls.set_xlabel("Stage 1 epoch")
    ax_cls.set_ylabel("validation weak-label CE (ln 2 dotted)")
    ax_cls.set_title("Stage 1's intent head on the validation trials (dot: kept epoch)")
    if ax_cls.get_legend_handles_labels()[0]:
        ax_cls.legend(fontsize=7, frameon=False)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> Path:
    from skeegvid.datasets import BCIIV2bLocal
    from skeegvid.evaluation.data import load_dataset, split_sessions
    from skeegvid.evaluation.grid import BUDGETS

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--options", nargs="+", default=list(OPTION_SETS), choices=OPTION_SETS)
    parser.add_argument("--arms", nargs="+", default=["yes", "no"], choices=["yes", "no"])
    parser.add_argument("--budget", default="cpu", choices=sorted(BUDGETS))
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--subjects", type=int, nargs="+", default=None, help="default: all nine")
    parser.add_argument("--max-epochs", type=int, default=None, help="override the budget's")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--device", default="cpu", help="torch device (rows record it)")
    parser.add_argument("--data", default=None, help="BCI IV-2b folder (default: SKEEGVID_DATA)")
    parser.add_argument("--out", default="benchmarks/results")
    parser.add_argument("--name", default="eegvid_ablation_2b", help="file stem of the results")
    parser.add_argument("--note", default="", help="a line under the title (e.g. 'smoke size')")
    parser.add_argument("--force", action="store_true", help="rerun rows already done")
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    warnings.filterwarnings("ignore", category=FutureWarning)
    argv = sys.argv[1:] if argv is None else list(argv)
    command = "python benchmarks/eegvid_ablation_2b.py " + " ".join(
        f"'{a}'" if " " in a else a for a in argv
    )

    stem = Path(args.out) / args.name
    stem.parent.mkdir(parents=True, exist_ok=True)
    path = stem.with_suffix(".json")
    stored = json.loads(path.read_text()) if path.exists() else {}
    rows = stored.get("rows", [])
    done = {_key(r) for r in rows}
    plan = [(n, a, s) for s in args.seeds for n in args.options for a in args.arms
            if a == "yes" or n == "paper" or changes_plain(n)]  # fmt: skip
    todo = [p for p in plan if args.force or _key(args, *p) not in done]
    print(f"{len(plan)} rows planned, {len(plan) - len(todo)} done, {len(todo)} to run")
    if todo:
        dataset = BCIIV2bLocal(path=args.data)
        X, y, metadata, _ = load_dataset(dataset, subjects=args.subjects)
        train = split_sessions(metadata, dataset)
    for name, arm, seed in todo:
        folder = checkpoint_folder(args.out, args.name, _key(args, name, arm, seed))
        resumes = " (resumes its checkpoint)" if folder.is_dir() and not args.force else ""
        if args.force:
            shutil.rmtree(folder, ignore_errors=True)
        print(f"-- {name} arm={arm} seed={seed}{resumes}", flush=True)
        row = {**run_row(name, arm, seed, args, X, y, train, folder), "command": command}
        rows = [r for r in rows if _key(r) != _key(row)] + [row]
        path.write_text(json.dumps({"command": command, "rows": rows}, indent=1))
        stem.with_suffix(".md").write_text(markdown(rows, command, args.note))
        plot(rows, stem.with_suffix(".png"))
        shutil.rmtree(folder, ignore_errors=True)  # the row is written: its fit is done
        print(f"   S2 valid acc {_fmt(row['valid_acc'], True)} % ({row['fit_time_s']:.0f} s)")
    if not todo and stored.get("command"):  # a re-render keeps the command that ran the rows
        command = stored["command"]
    if rows:  # a rerun with nothing left to do still re-renders both files
        path.write_text(json.dumps({"command": command, "rows": rows}, indent=1))
        stem.with_suffix(".md").write_text(markdown(rows, command, args.note))
        plot(rows, stem.with_suffix(".png"))
    return stem


if __name__ == "__main__":
    main()
