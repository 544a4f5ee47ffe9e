"""The report with rows of two recipes (budgets), and its figure (issue 33 part 5, issue 37)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from skeegvid.evaluation.gains_figure import gain_bars, plot_gains
from skeegvid.evaluation.recipes import recipe_label, recipe_line
from skeegvid.evaluation.report import _load, _paired, make_report

from .conftest import _row


def _lines(text, *parts):
    return [ln for ln in text.splitlines() if all(p in ln for p in parts)]


def _grid(budget, gains, *, patience, max_epochs, early_stopped=None, column="early_stopped"):
    """Pooled eegnet plain / TLP / compute-matched rows of one budget, 3 seeds x 3 subjects."""
    rows = []
    for seed, gain in enumerate(gains):
        for subject in ("all", "1", "2", "3"):
            for arm, win in (("no", 0.60), ("yes", 0.60 + gain), ("matched", 0.61)):
                row = _row("pooled", "eegnet", arm, seed, subject, win, win + 0.05, budget=budget)
                row.update(
                    fold="all",
                    patience=patience,
                    # the matched arm records its own epoch budget, not the recipe's cap
                    max_epochs=70 + seed if arm == "matched" else max_epochs,
                    stage1_epochs=40.0 if arm == "yes" else np.nan,
                    stage1_best_epoch=30.0 if arm == "yes" else np.nan,
                    stage2_epochs=30 + seed,
                    stage2_best_epoch=20 + seed,
                    hit_max_epochs=False,
                    objective="full" if arm == "yes" else "-",
                )
                if early_stopped is not None and arm == "matched":
                    row[column] = early_stopped[seed]
                rows.append(row)
    return rows


@pytest.fixture
def two_recipes(tmp_path):
    cpu = _grid("cpu", [0.001, -0.003, 0.002], patience=10, max_epochs=150)
    paper = _grid(
        "paper", [0.05, 0.06, 0.055], patience=100, max_epochs=10000, early_stopped=[1, 0, 1]
    )
    path = tmp_path / "results.csv"
    frame = pd.DataFrame(cpu + paper)
    frame.loc[frame["budget"] == "cpu", "early_stopped"] = np.nan  # not recorded by older runs
    frame["versions"] = "skeegvid=0.1;torch=2.9.1"
    frame.to_csv(path, index=False)
    return path


def test_recipes_are_named_with_learning_rates_patience_and_cap(two_recipes):
    frame = _load(two_recipes)
    assert recipe_label(frame, "cpu") == "cpu (lr 1e-3 / 1e-3, patience 10, ≤ 150 epochs)"
    assert recipe_label(frame, "paper") == ("paper (lr 3e-4 / 1e-4, patience 100, ≤ 10,000 epochs)")
    line = recipe_line(frame)
    assert line.startswith("Recipes `cpu`: lr 1e-3 (Stage 1) / 1e-3 (Stage 2)")
    assert "`paper`: lr 3e-4 (Stage 1) / 1e-4 (Stage 2), patience 100" in line


def test_a_results_file_of_two_budgets_renders_both_side_by_side(two_recipes, tmp_path):
    text = make_report(two_recipes, tmp_path / "out").read_text()
    # 2 budgets x 3 arms x 3 seeds = 18 fits, each with one overall and three subject rows
    assert "18 runs (fits) in the study's setting, 72 rows" in text
    # accuracy table: the two recipes of each arm next to each other, the study beside
    table = text.split("## Pooled cross-session")[1].split("###")[0]
    arms = [ln.split("|")[1:5] for ln in table.splitlines() if ln.startswith("| eegnet")]
    arms = [[c.strip() for c in a] for a in arms]
    assert [(a[1], a[3]) for a in arms[:2]] == [("no", "cpu"), ("no", "paper")]
    (tlp_paper,) = _lines(table, "| eegnet | yes |", "| paper |")
    assert "65.50 ± 0.50" in tlp_paper and "76.42 (= 70.01 + 6.41)" in tlp_paper
    assert "`paper`: lr 3e-4 (Stage 1) / 1e-4 (Stage 2), patience 100, ≤ 10,000 epochs" in table
    # the verdict per recipe: one column per recipe, named in full, beside the study's
    summary = text.split("### Verdict per recipe")[1].split("### Details")[0]
    (header,) = _lines(summary, "| dataset | protocol | claim |")
    assert "cpu (lr 1e-3 / 1e-3, patience 10, ≤ 150 epochs)" in header
    assert "paper (lr 3e-4 / 1e-4, patience 100, ≤ 10,000 epochs)" in header
    (claim,) = _lines(summary, "| Stage 1 helps (vs plain) | eegnet |")
    cpu_cell, paper_cell = claim.split("|")[5:7]
    assert "**not held**" in cpu_cell and "3 fits / 3 seeds" in cpu_cell
    assert "**held**" in paper_cell and "+5.50" in paper_cell and "3 fits / 3 seeds" in paper_cell
    assert claim.rstrip(" |").endswith("+6.41 points")
    # the details name the recipe of each claim, and the pair-level numbers are labelled
    details = text.split("### Details")[1].split("## Training")[0]
    assert len(_lines(details, "| Stage 1 helps (vs plain) | eegnet | paper |")) == 1
    assert len(_lines(details, "| Stage 1 helps (vs plain) | eegnet | cpu |")) == 1


def test_the_training_table_shows_epochs_per_arm_and_recipe_and_the_own_early_stop(
    two_recipes, tmp_path
):
    text = make_report(two_recipes, tmp_path / "out").read_text()
    training = text.split("## Training")[1].split("## Figure")[0]
    assert "stopped on patience before its cap" in training
    assert "S2 epochs run (restored)" in training
    assert "Recorded with the rows: versions: skeegvid=0.1;torch=2.9.1." in text
    (matched_paper,) = _lines(training, "| matched |", "| paper |")
    assert "| 31.0 (21.0) |" in matched_paper and matched_paper.rstrip().endswith("| 2 of 3 |")
    (matched_cpu,) = _lines(training, "| matched |", "| cpu |")
    assert matched_cpu.rstrip().endswith("| – |")  # not recorded: no count, not "0 of 3"
    (tlp,) = _lines(training, "| eegnet | yes |", "| paper |")
    assert "| 40.0 (30.0) |" in tlp
    # the matched arm's own epoch budget is not the recipe's cap
    assert "≤ 10,000 epochs" in training and "70" not in training.split("\n\n")[1]


def test_a_file_without_the_early_stop_column_reports_it_as_not_recorded(tmp_path):
    path = tmp_path / "results.csv"
    pd.DataFrame(_grid("cpu", [0.01, 0.0, 0.02], patience=10, max_epochs=150)).to_csv(
        path, index=False
    )
    text = make_report(path, tmp_path / "out").read_text()
    (matched,) = _lines(text.split("## Training")[1], "| matched |")
    assert matched.rstrip().endswith("| – |")
    assert "Recorded with the rows" not in text
    # the runner's column, and the other spelling, are both read
    for column, flags, count in (
        ("early_stopped", [0, 0, 1], "1"),
        ("stopped_early", [1, 1, 0], "2"),
    ):
        rows = _grid("cpu", [0.01, 0.0, 0.02], patience=10, max_epochs=150,
                     early_stopped=flags, column=column)  # fmt: skip
        pd.DataFrame(rows).to_csv(path, index=False)
        text = make_report(path, tmp_path / "out").read_text()
        (matched,) = _lines(text.split("## Training")[1], "| matched |")
        assert matched.rstrip().endswith(f"| {count} of 3 |")


def test_the_gains_figure_has_a_legend_a_zero_line_and_a_marker_per_seed(two_recipes, tmp_path):
    pairs = _paired(_load(two_recipes), "seed")
    panels = gain_bars(pairs)
    assert [title for title, _ in panels] == ["bciciv2b pooled, cpu", "bciciv2b pooled, paper"]
    (entry,) = panels[0][1]
    assert entry["window_seeds"].tolist() == [0, 1, 2]
    fig = plot_gains(pairs, tmp_path / "gains.png")
    assert (tmp_path / "gains.png").read_bytes()[:4] == b"\x89PNG"
    ax = fig.axes[0]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert {"window (mean)", "trial (mean)", "seed 0", "seed 1", "seed 2"} <= set(labels)
    assert "study's gain" in labels
    zero = [ln for ln in ax.get_lines() if list(ln.get_ydata()) == [0, 0]]
    assert zero and zero[0].get_linestyle() == "--"
    # one marker per seed and level, each seed its own shape: a change of 0 still shows
    points = [c for c in ax.collections if len(c.get_offsets()) == 1]
    assert len(points) == 3 * 2 + 1  # 3 seeds x (window, trial) + the study's diamond
    shapes = {tuple(map(tuple, c.get_paths()[0].vertices.round(3))) for c in points[:3]}
    assert len(shapes) == 3


def test_a_change_of_zero_is_drawn_on_the_zero_line(tmp_path):
    path = tmp_path / "results.csv"
    pd.DataFrame(_grid("cpu", [0.0, 0.0, 0.0], patience=10, max_epochs=150)).to_csv(
        path, index=False
    )
    fig = plot_gains(_paired(_load(path), "seed"), tmp_path / "gains.png")
    ys = [c.get_offsets()[0][1] for c in fig.axes[0].collections if len(c.get_offsets()) == 1]
    assert ys.count(0.0) == 6  # every seed's marker, at both levels, sits on the line


def _one_folder_per_recipe(results_csv, tmp_path) -> list:
    """``tmp_path/<budget>/results.csv`` for each budget of the file, as a grid writes it."""
    frame = pd.read_csv(results_csv)
    for budget in ("cpu", "paper"):
        (tmp_path / budget).mkdir()
        frame[frame["budget"] == budget].to_csv(tmp_path / budget / "results.csv", index=False)
    return [tmp_path / "cpu", tmp_path / "paper"]


def test_one_report_from_a_results_file_per_recipe(two_recipes, tmp_path):
    """Each grid keeps its own folder (one per recipe); the report reads them as one."""
    files = [grid / "results.csv" for grid in _one_folder_per_recipe(two_recipes, tmp_path)]
    joined = make_report(files, tmp_path / "joined").read_text()
    assert f"Source: `{files[0]}`, `{files[1]}`: 18 runs (fits)" in joined
    whole = make_report(two_recipes, tmp_path / "whole").read_text()
    assert joined.split("## Pooled cross-session")[1] == whole.split("## Pooled cross-session")[1]


def test_the_recipes_script_writes_one_report_from_both_grids(two_recipes, tmp_path, monkeypatch):
    from .conftest import load_benchmark

    grids = _one_folder_per_recipe(two_recipes, tmp_path)
    out = tmp_path / "recipes"
    argv = ["recipes_2b.py", "--grids", *map(str, grids), "--out", str(out)]
    monkeypatch.setattr("sys.argv", argv)
    load_benchmark("recipes_2b").main()
    text = (out / "report.md").read_text()
    assert "### Verdict per recipe" in text and (out / "gains.png").is_file()
    assert not (out / "results.csv").exists()  # the rows stay in their grids' folders
