"""Which runs of the BCI IV-2b grids (issues 12, 13 and 33) are done, and what the rest costs.

Reads the committed ``results.csv`` files; for every cell of the issues'
grids it counts the seeds (and, for leave-one-subject-out, the folds) done,
and estimates the single-thread fit time of what is missing from the median
fit time of the same (model, Stage 1 arm) in the files. The paper recipe
(issue 33: ``--budget paper``, never run at this size) is estimated per epoch
instead: epochs expected per stage times the time of one epoch (see
:func:`paper_estimate`). Writes ``benchmarks/results/grid_status.md`` and
prints it.

    python benchmarks/grid_status.py
    nice -n 10 python benchmarks/grid_status.py --measure   # time a few epochs first
    python benchmarks/grid_status.py --in-flight ../grid/benchmarks/results/bciciv2b_pooled_paper
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from skeegvid.evaluation.results import read_results, select_rows  # noqa: E402

RESULTS = ROOT / "benchmarks" / "results"
POOLED, UNLABELED = "bciciv2b_pooled_cpu", "bciciv2b_pooled_cpu_unlabeled"
QUICK = "bciciv2b_pooled_quick_s1fix"
TLP = {"pretrain": "yes", "objective": "full", "lambda_cls": "0.1", "predictor": "rope"}
TRAIN = {"stage1_data": "train", "label_fraction": "1"}
#: A leave-one-subject-out fold trains on 8 subjects' five sessions: about 1.5
#: times a pooled fit's three sessions of nine (used only where none was measured).
LOSO_FOLD_COST = 1.5
#: Pooled Stage 1 on the evaluation sessions too: about twice the trials (EEGNet: 1.9x).
TRANSDUCTIVE_COST = 1.9
#: A LOSO fold's Stage 1 with the held-out subject's EEG: nine subjects' trials, not eight.
LOSO_TRANSDUCTIVE_COST = 9 / 8
#: Marks an issue-13 cell whose runs are an issue-12 cell's (counted once in the total).
SHARED_MARK = " (= issue 12's)"


def _cells() -> list[tuple[str, str | tuple[str, ...], str, dict, list[int]]]:
    """(issue, folder or folders, cell name, column match, seeds required) of every cell."""
    cells = []
    for model, seeds in [("eegnet", range(5)), ("shallow", range(3))]:
        for arm, match in [
            ("plain", {"pretrain": "no"}),
            ("TLP", TLP),
            ("compute-matched", {"pretrain": "matched"}),
        ]:
            cells.append(
                (
                    "12",
                    POOLED,
                    f"pooled cpu {model} {arm}",
                    {"model": model, **match, **TRAIN},
                    list(seeds),
                )
            )
    for model in ("deep4", "conformer", "eegvid"):
        for arm, match in [("plain", {"pretrain": "no"}), ("TLP", TLP)]:
            cells.append(
                ("12", QUICK, f"pooled quick {model} {arm}", {"model": model, **match}, [0, 1, 2])
            )
    for protocol in ("within", "loso"):
        for model in ("eegnet", "shallow"):
            for arm, match in [("plain", {"pretrain": "no"}), ("TLP", TLP)]:
                cells.append(
                    (
                        "12",
                        f"bciciv2b_{protocol}_cpu",
                        f"{protocol} cpu {model} {arm}",
                        {"model": model, **match},
                        [0, 1, 2],
                    )
                )
    ablations = [("CE-only", {"objective": "ce"})]
    ablations += [(f"λ={lam}", {"lambda_cls": lam}) for lam in ("0", "0.2", "0.3")]
    ablations += [(pred, {"predictor": pred}) for pred in ("lstm", "gru", "transformer")]
    for name, change in ablations:
        cells.append(
            (
                "12",
                POOLED,
                f"ablation eegnet {name}",
                {"model": "eegnet", **TLP, **change, **TRAIN},
                [0, 1, 2],
            )
        )
    for model in ("eegnet", "shallow"):
        for arm, match in [
            ("plain", {"pretrain": "no", **TRAIN}),
            ("TLP train", {**TLP, **TRAIN}),
            ("TLP train+test", {**TLP, "stage1_data": "train+test"}),
        ]:
            in_pooled = arm != "TLP train+test"
            # issue 12 asks the same seeds 0-4 of EEGNet, but only 0-2 of Shallow
            shared = in_pooled and model == "eegnet"
            cells.append(
                (
                    "13",
                    POOLED if in_pooled else UNLABELED,
                    f"pooled cpu {model} {arm}" + (SHARED_MARK if shared else ""),
                    {"model": model, **match},
                    list(range(5)),
                )
            )
        for fraction in ("0.1", "0.25", "0.5"):
            for arm, match in [("plain", {"pretrain": "no"}), ("TLP", TLP)]:
                cells.append(
                    (
                        "13",
                        UNLABELED,
                        f"scarcity {model} {fraction} {arm}",
                        {
                            "model": model,
                            **match,
                            "label_fraction": fraction,
                            "stage1_data": "train",
                        },
                        [0, 1, 2],
                    )
                )
        for arm, match in [
            ("plain", {"pretrain": "no"}),
            ("TLP train", {**TLP, "stage1_data": "train"}),
            ("TLP train+test", {**TLP, "stage1_data": "train+test"}),
        ]:
            # plain and train-only are issue 12's LOSO runs (share_runs.py copies them)
            shared = arm != "TLP train+test"
            cells.append(
                (
                    "13",
                    ("bciciv2b_loso_cpu_unlabeled", "bciciv2b_loso_cpu")
                    if shared
                    else "bciciv2b_loso_cpu_unlabeled",
                    f"loso cpu {model} {arm}" + (SHARED_MARK if shared else ""),
                    {"model": model, **match},
                    [0, 1, 2],
                )
            )
    return cells


def _frames() -> dict[str, pd.DataFrame]:
    return {p.parent.name: read_results(p) for p in RESULTS.glob("*/results.csv")}


def _fit_minutes(frames, model, pretrain, stage1_data, budget, protocol="pooled") -> float:
    """Median single-run fit time (min) of this arm in the ``protocol`` files; NaN if none."""
    times = []
    for name, frame in frames.items():
        if protocol not in name or frame.empty:
            continue
        rows = select_rows(
            frame,
            model=model,
            pretrain=pretrain,
            stage1_data=stage1_data,
            budget=budget,
            label_fraction="1",
            **({"subject": "all"} if protocol == "pooled" else {}),
        )
        times.extend(rows["fit_time"].dropna().tolist())
    return float(np.median(times)) / 60 if times else float("nan")


def _cost(frames, model, pretrain, stage1_data, budget, loso: bool) -> float:
    """Minutes per missing unit: measured where the arm ran, else scaled from what did."""
    fit = lambda *arm, protocol: _fit_minutes(frames, model, *arm, budget, protocol)  # noqa: E731
    if loso:
        measured = fit(pretrain, stage1_data, protocol="loso")
        if np.isfinite(measured):
            return measured
        if stage1_data == "train+test":
            return LOSO_TRANSDUCTIVE_COST * _cost(frames, model, "yes", "train", budget, loso)
        return LOSO_FOLD_COST * _cost(frames, model, pretrain, stage1_data, budget, loso=False)
    measured = fit(pretrain, stage1_data, protocol="pooled")
    if np.isnan(measured) and stage1_data == "train+test":
        return TRANSDUCTIVE_COST * fit("yes", "train", protocol="pooled")
    return measured


def status() -> pd.DataFrame:
    frames = _frames()
    rows = []
    for issue, folder, name, match, seeds in _cells():
        folders = (folder,) if isinstance(folder, str) else folder
        found = [frames[f] for f in folders if f in frames and not frames[f].empty]
        frame = pd.concat(found) if found else pd.DataFrame()
        done = select_rows(frame, **match) if not frame.empty else frame
        loso = name.startswith("loso")
        units = [(s, f) for s in seeds for f in (range(1, 10) if loso else ["all"])]
        # a within-subject run's rows carry each subject as its fold: a seed is one unit
        have = set()
        if not done.empty:
            folds = done["fold"] if loso else ["all"] * len(done)
            have = {(int(s), str(f)) for s, f in zip(done["seed"], folds)}
        missing = [u for u in units if (u[0], str(u[1])) not in have]
        budget = "quick" if "quick" in name else "cpu"
        data = match.get("stage1_data", "train")
        per_fit = _cost(frames, match["model"], match["pretrain"], data, budget, loso)
        rows.append(
            {
                "issue": issue,
                "cell": name,
                "seeds": f"{seeds[0]}-{seeds[-1]}",
                "done": f"{len(units) - len(missing)} of {len(units)}",
                "missing core-h (est.)": round(len(missing) * per_fit / 60, 1),
            }
        )
    return pd.DataFrame(rows)


# -- issue 33: the paper recipe on pooled 2b ----------------------------------------------
PAPER = "bciciv2b_pooled_paper"
PAPER_MODELS, PAPER_SEEDS = ("eegnet", "shallow"), (0, 1, 2)
#: lr of (Stage 1, Stage 2) under cpu and paper; patience and cap under paper
CPU_LR, PAPER_LR, PAPER_PATIENCE, PAPER_CAP = (1e-3, 1e-3), (3e-4, 1e-4), 100, 10_000
EPOCH_TIMES = RESULTS / "paper_epoch_times.json"


def _pooled_cpu(frames, model: str) -> pd.DataFrame:
    frame = frames.get(POOLED, pd.DataFrame())
    rows = select_rows(frame, model=model, subject="all", **TRAIN)
    return rows[rows["lambda_cls"].isin(["0.1", "-"]) & rows["predictor"].isin(["rope", "-"])]


def epoch_seconds(frames, model: str, measured: bool = False) -> tuple[float, float]:
    """(Stage 1, Stage 2) seconds per epoch: from the cpu runs, or measured (``--measure``).

    From the committed cpu runs: a plain fit's time over its epochs gives
    Stage 2's (the same network and data); a TLP fit's time less its Stage 2
    epochs, over its Stage 1 epochs, gives Stage 1's. Medians over seeds.
    """
    if measured and EPOCH_TIMES.is_file():
        measured = json.loads(EPOCH_TIMES.read_text()).get(model)
        if measured:
            return float(measured["stage1_s"]), float(measured["stage2_s"])
    rows = _pooled_cpu(frames, model)
    plain = rows[rows["pretrain"] == "no"]
    t2 = float(np.median(plain["fit_time"] / plain["stage2_epochs"]))
    tlp = rows[rows["pretrain"] == "yes"]
    t1 = float(np.median((tlp["fit_time"] - t2 * tlp["stage2_epochs"]) / tlp["stage1_epochs"]))
    return t1, t2


def expected_epochs(frames, model: str, scenario: str) -> dict[str, float]:
    """Epochs per stage and arm under the paper recipe, from the cpu runs' restored epochs.

    ``"low"``: the best epoch comes where it came under cpu, then patience
    100 runs. ``"central"``: the best epoch comes later by the ratio of the
    learning rates (Stage 1 x3.3, Stage 2 x10), then patience 100. Capped at
    10,000. The matched arm would stop on its own patience like the plain
    arm, or at the TLP run's two stages' epochs: where the plain arm stops
    first, the benchmark writes the plain run's rows for it and it costs
    nothing; otherwise it runs those epochs.
    """
    rows = _pooled_cpu(frames, model)

    def stage(arm: str, column: str, index: int) -> float:
        best = float(np.median(rows.loc[rows["pretrain"] == arm, column]))
        scale = CPU_LR[index] / PAPER_LR[index] if scenario == "central" else 1.0
        return min(best * scale + PAPER_PATIENCE, PAPER_CAP)

    plain = stage("no", "stage2_best_epoch", 1)
    s1, s2 = stage("yes", "stage1_best_epoch", 0), stage("yes", "stage2_best_epoch", 1)
    matched = 0.0 if plain <= s1 + s2 else s1 + s2
    return {"plain": plain, "tlp_s1": s1, "tlp_s2": s2, "matched": matched}


def paper_estimate(frames, measured: bool = False) -> pd.DataFrame:
    """Single-thread hours of the paper-recipe cells still missing, in two scenarios."""
    done = frames.get(PAPER, pd.DataFrame())
    rows = []
    for model in PAPER_MODELS:
        t1, t2 = epoch_seconds(frames, model, measured)
        for arm, pretrain in [("plain", "no"), ("TLP", "yes"), ("compute-matched", "matched")]:
            have = set()
            if not done.empty:
                have = set(select_rows(done, model=model, pretrain=pretrain, subject="all").seed)
            missing = [s for s in PAPER_SEEDS if s not in {int(v) for v in have}]
            row = {"cell": f"pooled paper {model} {arm}", "seeds": "0-2"}
            row["done"] = f"{len(PAPER_SEEDS) - len(missing)} of {len(PAPER_SEEDS)}"
            for scenario in ("low", "central"):
                e = expected_epochs(frames, model, scenario)
                epochs = {"plain": (0, e["plain"]), "TLP": (e["tlp_s1"], e["tlp_s2"])}
                s1, s2 = epochs.get(arm, (0, e["matched"]))
                row[f"epochs S1+S2 ({scenario})"] = f"{s1:.0f}+{s2:.0f}"
                row[f"missing core-h ({scenario})"] = round(
                    len(missing) * (s1 * t1 + s2 * t2) / 3600, 1
                )
            row["s/epoch S1, S2"] = f"{t1:.1f}, {t2:.1f}"
            row["missing core-h (as run)"] = _as_run(done, model, pretrain, len(missing))
            rows.append(row)
    return pd.DataFrame(rows)


def _as_run(done: pd.DataFrame, model: str, pretrain: str, n_missing: int) -> float:
    """The missing fits at the median fit time of the arm's finished paper fits (NaN: none).

    A compute-matched run that repeated its plain run was written from it without
    a fit: where every finished one did, the arm costs nothing.
    """
    if done.empty:
        return np.nan
    rows = select_rows(done, model=model, pretrain=pretrain, subject="all")
    if pretrain == "matched" and len(rows):
        plain = select_rows(done, model=model, pretrain="no", subject="all")
        epochs = dict(zip(plain["seed"].astype(int), plain["stage2_epochs"]))
        if all(epochs.get(int(s)) == e for s, e in zip(rows["seed"], rows["stage2_epochs"])):
            return 0.0
    seconds = pd.to_numeric(rows["fit_time"], errors="coerce").dropna()
    return round(n_missing * float(seconds.median()) / 3600, 1) if len(seconds) else np.nan


def measure_epochs(n_epochs: int = 2) -> dict:
    """Time ``n_epochs`` of each stage of each paper model on pooled 2b (1 thread); save them.

    One TLP fit per model at the paper's learning rates; the epoch times are
    skorch's per-epoch durations (``dur``), so data preparation is left out.
    Stage 2 of a TLP fit is the plain network's training on the same data.
    """
    import torch

    from skeegvid.datasets import BCIIV2bLocal
    from skeegvid.evaluation.data import load_dataset, split_sessions
    from skeegvid.evaluation.grid import make_estimator

    torch.set_num_threads(1)
    data = BCIIV2bLocal()
    X, y, meta, _ = load_dataset(data)
    train = split_sessions(meta, data)
    X, y = X[train], y[train]
    times = {}
    for model in PAPER_MODELS:
        est = make_estimator(
            model, pretrain=True, seed=0, sfreq=250.0, budget="paper", max_epochs=n_epochs
        )
        clf = est.fit(X, y).named_steps["classifier"]
        times[model] = {
            "stage1_s": float(np.median(clf.pretrainer_.history_[:, "dur"])),
            "stage2_s": float(np.median(clf.history_[:, "dur"])),
        }
        print(model, times[model], flush=True)
    times["note"] = (
        f"median of {n_epochs} epochs per stage (skorch's dur), 1 thread; load average "
        f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores (a shared machine)"
    )
    EPOCH_TIMES.write_text(json.dumps(times, indent=1) + "\n")
    return times


def in_flight(folder: Path) -> pd.DataFrame:
    """The fits cut off or still running under ``folder/checkpoints`` (one row per stage).

    Read from their :class:`~skeegvid.callbacks.TrainingCheckpoint` files
    (git-ignored: what this machine holds when the status is written).
    """
    import torch

    rows = []
    for path in sorted(folder.glob("checkpoints/*/stage*/training_checkpoint.pt")):
        state = torch.load(path, map_location="cpu", weights_only=True)
        history = json.loads(state["history"])
        # the score each stage stops and restores on: Stage 1's selection score, else
        # the validation loss
        score = "valid_selection" if "valid_selection" in history[0] else "valid_loss"
        scored = [r for r in history if r.get(score) is not None]
        best = min(scored, key=lambda r: r[score])["epoch"] if scored else np.nan
        durations = [r["dur"] for r in history if "dur" in r][-20:]
        per_epoch = float(np.median(durations)) if durations else np.nan
        # a stage stops after `patience` epochs without a better score: that many are
        # left at least (a better epoch starts the count again; no score yet: all of them)
        last_best = int(best) if scored else 0
        left = 0 if state["finished"] else max(1, last_best + PAPER_PATIENCE - len(history))
        rows.append(
            {
                "fit": path.parent.parent.name.rsplit("-", 1)[0],
                "stage": path.parent.name,
                "epochs run": len(history),
                "best epoch": best,
                "finished": bool(state["finished"]),
                "s/epoch (last 20)": round(per_epoch, 1),
                "epochs left (at least)": left,
                "h left (at least)": round(left * per_epoch / 3600, 2),
            }
        )
    return pd.DataFrame(rows)


def main() -> None:
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--measure", action="store_true", help="time a few epochs per model")
    parser.add_argument(
        "--in-flight",
        type=Path,
        default=RESULTS / "bciciv2b_pooled_paper",
        metavar="OUT",
        help="the paper grid's output folder whose checkpoints to read (default: this "
        "checkout's; e.g. the clone that runs the grid)",
    )
    args = parser.parse_args()
    if args.measure:
        measure_epochs()
    table = status()
    lines = [
        "# BCI IV-2b grids: done and missing",
        "",
        "Command: `python benchmarks/grid_status.py`. A unit is one seed (pooled, within) or "
        "one (seed, fold) (leave-one-subject-out). The estimate is the missing units times "
        "the median measured fit time (one thread) of the same arm, budget and protocol. "
        "Where that was never measured: a LOSO fold is ×1.5 a pooled fit, a pooled "
        "transductive Stage 1 ×1.9 the pooled TLP fit, a LOSO transductive one ×9/8 the "
        "LOSO TLP fit (nine subjects' trials, not eight); NaN where nothing was measured.",
        "",
    ]
    for issue, block in table.groupby("issue"):
        hours = block["missing core-h (est.)"]
        is_shared = block["cell"].str.endswith(SHARED_MARK)
        own, shared = hours[~is_shared].sum(), hours[is_shared].sum()
        # "(and 0 of issue 12's)" would say nothing: print only what rounds to an hour
        also = f" (and {shared:.0f} of issue 12's, the same runs)" if shared >= 0.5 else ""
        lines += [
            f"## Issue {issue}: about {own:.0f} single-thread hours missing{also}",
            "",
            block.drop(columns="issue").to_markdown(index=False),
            "",
        ]
    paper = paper_estimate(_frames())
    low, central = paper["missing core-h (low)"].sum(), paper["missing core-h (central)"].sum()
    source = "from the committed cpu runs' single-thread fit times"
    measured = ""
    if EPOCH_TIMES.is_file():
        again = paper_estimate(_frames(), measured=True)
        note = json.loads(EPOCH_TIMES.read_text()).get("note", "")
        measured = (
            f" With the epoch times measured by `--measure` ({note}) instead: "
            f"{again['missing core-h (low)'].sum():.0f} to "
            f"{again['missing core-h (central)'].sum():.0f} single-thread hours "
            "(s/epoch S1, S2: "
            + "; ".join(
                f"{cell.split()[2]} {times}"
                for cell, times in zip(again["cell"][::3], again["s/epoch S1, S2"][::3])
            )
            + ")."
        )
    as_run = paper["missing core-h (as run)"].sum()
    lines += [
        f"## Issue 33: the paper recipe, about {low:.0f} to {central:.0f} single-thread hours "
        f"missing by the epoch estimate, at least {as_run:.0f} as its fits have run",
        "",
        "`--budget paper` (lr 3e-4 / 1e-4, patience 100, up to 10,000 epochs), pooled 2b, "
        "seeds 0-2, in `benchmarks/results/bciciv2b_pooled_paper/`. The estimate is per "
        "epoch: the epochs each "
        "stage is expected to run times the time of "
        f"one epoch ({source}). Low: each stage's best epoch comes where it came under cpu "
        "(lr 1e-3, patience 10), then 100 epochs of patience. Central: the best epoch comes "
        "later by the ratio of the learning rates (Stage 1 ×3.3, Stage 2 ×10). The matched arm "
        "costs nothing where the plain arm stops on its own patience before the TLP run's two "
        "stages' epochs (the benchmark then writes the plain run's rows for it), and those "
        "epochs otherwise. "
        f"With `--n-jobs 2` on two cores the wall time is about half: {low / 2:.0f} to "
        f"{central / 2:.0f} h.{measured} *As run*: the missing fits at the median fit "
        "time of the arm's finished paper fits (one thread, beside other fits; NaN where "
        f"none recorded one): {as_run:.0f} single-thread hours where known.",
        "",
        paper.to_markdown(index=False),
        "",
    ]
    flight = in_flight(args.in_flight)
    if len(flight):
        lines += [
            "### Paper-recipe fits in flight on this machine",
            "",
            "From their mid-fit checkpoints when this file was written. A stage stops after "
            "100 epochs without a better score (Stage 1: its selection score; Stage 2: the "
            "validation loss) and restores the best epoch, so an unfinished stage has at "
            "least its best epoch + 100 − its epochs run left (more where it still improves); "
            "s/epoch is the median wall time of the last 20 epochs beside other fits on 2 "
            "cores (a Stage 1 still to come is not counted).",
            "",
            flight.to_markdown(index=False),
            "",
            "Where a stage has already run more epochs than the estimate's central column "
            "gives it, the estimate above is low.",
            "",
        ]
    text = "\n".join(lines)
    (RESULTS / "grid_status.md").write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
