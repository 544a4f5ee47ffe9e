"""benchmarks/paired_arms.py: arms from two folders, paired on (seed, subject)."""

from __future__ import annotations

import json

import pandas as pd
import pytest

from .conftest import _row, load_benchmark


@pytest.fixture(scope="module")
def paired_arms():
    return load_benchmark("paired_arms")


def _folder(path, rows):
    path.mkdir()
    pd.DataFrame(rows).to_csv(path / "results.csv", index=False)
    return path


def test_arms_of_two_folders_are_paired_per_subject(tmp_path, paired_arms):
    subjects = [str(s) for s in range(1, 6)]
    base = [
        _row("within", "eegvid", "yes", seed, s, 0.60 + 0.01 * int(s), 0.70, budget="cpu")
        for seed in (0, 1)
        for s in subjects
    ]
    # the other folder is 2 points better on every subject of seed 0, and lacks seed 1
    new = [
        _row("within", "eegvid", "yes", 0, s, 0.62 + 0.01 * int(s), 0.69, budget="cpu")
        for s in subjects
    ]
    a, b = _folder(tmp_path / "new", new), _folder(tmp_path / "base", base)
    out = tmp_path / "cmp"
    assert (
        paired_arms.main(
            [
                "--arm",
                f"new={a}:eegvid:yes",
                "--arm",
                f"base={b}:eegvid:yes",
                "--compare",
                "new-base",
                "--out",
                str(out),
            ]
        )  # fmt: skip
        == 0
    )
    summary = json.loads(out.with_suffix(".json").read_text())
    assert summary["arms"]["base"]["n_fits"] == 10 and summary["arms"]["new"]["n_fits"] == 5
    comp = summary["comparisons"][0]
    assert comp["n_pairs"] == 5  # seed 1 has no partner
    window, trial = comp["stats"]["window"], comp["stats"]["trial"]
    assert window["unit"] == "subject" and window["n"] == 5 and window["k"] == 5
    assert window["mean"] == pytest.approx(0.02) and trial["mean"] == pytest.approx(-0.01)
    assert "**held**" in out.with_suffix(".md").read_text()


def test_two_backbones_are_paired_on_seed_and_subject(tmp_path, paired_arms):
    rows = [
        _row("within", model, "no", 0, s, acc + 0.01 * int(s), 0.7, budget="cpu")
        for model, acc in (("eegvid", 0.60), ("eegnet", 0.65))
        for s in ("1", "2", "3")
    ]
    folder, out = _folder(tmp_path / "both", rows), tmp_path / "cmp"
    arms = ["--arm", f"vid={folder}:eegvid:no", "--arm", f"net={folder}:eegnet:no"]
    paired_arms.main([*arms, "--compare", "vid-net", "--out", str(out)])
    comp = json.loads(out.with_suffix(".json").read_text())["comparisons"][0]
    assert comp["n_pairs"] == 3
    assert comp["stats"]["window"]["mean"] == pytest.approx(-0.05)


def test_a_bad_arm_is_refused(paired_arms):
    with pytest.raises(ValueError, match="LABEL=FOLDER:MODEL:PRETRAIN"):
        paired_arms.parse_arm("folder:eegvid")
