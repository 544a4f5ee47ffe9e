"""Which runs of the BCI IV-2b grids (issues 12 and 13) are done, and what the rest costs.

Reads the committed ``results.csv`` files; for every cell of the two issues'
grids it counts the seeds (and, for leave-one-subject-out, the folds) done,
and estimates the single-thread fit time of what is missing from the median
fit time of the same (model, Stage 1 arm) in the files. Writes
``benchmarks/results/grid_status.md`` and prints it.

    python benchmarks/grid_status.py
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from skeegvid.evaluation.results import _read_results, select_rows  # noqa: E402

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
    return {p.parent.name: _read_results(p) for p in RESULTS.glob("*/results.csv")}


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


def main() -> None:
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
    text = "\n".join(lines)
    (RESULTS / "grid_status.md").write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
