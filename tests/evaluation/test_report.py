"""The benchmark report: tables, the study's numbers, paired Stage 1 changes, the figure."""

from __future__ import annotations

import matplotlib
import numpy as np
import pytest

from skeegvid.evaluation.gains_figure import gain_bars
from skeegvid.evaluation.report import _load, _paired, make_report


def _line(text, *starts):
    return [ln for ln in text.splitlines() if all(s in ln for s in starts)]


def test_report_numbers_and_k_of_n(results_csv, tmp_path):
    report = make_report(results_csv, tmp_path / "report")
    text = report.read_text()
    assert (tmp_path / "report" / "gains.png").read_bytes()[:4] == b"\x89PNG"
    # main table: mean ± sd over seeds next to the study's numbers
    (plain,) = _line(text, "| eegnet | no |")
    assert "71.00 ± 1.00" in plain and "75.00 ± 0.00" in plain and "70.01 ± 0.19" in plain
    (tlp,) = _line(text, "| eegnet | yes |")
    assert "72.00 ± 2.00" in tlp and "77.33 ± 3.06" in tlp and "76.42 (= 70.01 + 6.41)" in tlp
    (anchor,) = _line(text, "| tsrl |")
    assert "71.60" in anchor and "| – |" in anchor
    # paired Stage 1 change: window deltas +2, +3, -2 points
    (gain,) = _line(text, "| eegnet | λ=0.1, rope |")
    cells = [c.strip() for c in gain.strip("|").split("|")]
    assert cells[2] == "quick"  # the recipe
    assert cells[3] == "+1.00 ± 2.65" and cells[4] == "2 of 3"  # window, over seeds
    assert cells[5] == "+2.33 ± 3.06" and cells[6] == "2 of 3"  # trial, over seeds
    assert cells[7] == "4 of 6"  # (seed, subject) pairs, window
    assert cells[8] == "2 of 2"  # subjects (averaged over seeds), window
    assert cells[10] == "+2.00, +3.00, -2.00" and cells[11] == "+6.41"
    # subject-wise protocol: mean over subjects, study's TLP number and gain
    (within,) = _line(text, "| eegvid | yes |")
    assert "66.00 ± 0.00" in within and "73.18" in within
    (within_gain,) = _line(text, "| eegvid | λ=0.1, rope |")
    assert "+6.00 ± 0.00" in within_gain and "+6.31" in within_gain


def test_report_leaves_the_matplotlib_backend_alone(results_csv, tmp_path, monkeypatch):
    def no_backend_switch(*args, **kwargs):
        raise AssertionError("the report must not switch the matplotlib backend")

    monkeypatch.setattr(matplotlib, "use", no_backend_switch)
    make_report(results_csv, tmp_path)
    assert (tmp_path / "gains.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_claims_report_statistics_at_the_unit_of_replication(results_csv, tmp_path):
    from skeegvid.evaluation.claims import claim_rows, paired_stats
    from skeegvid.evaluation.results import _read_results

    stats = paired_stats([0.01, 0.02, 0.03, 0.04, 0.05, 0.06])
    assert stats["k"] == 6 and stats["n"] == 6
    assert stats["mean"] == pytest.approx(0.035)
    assert 0 < stats["low"] < stats["mean"] < stats["high"]
    assert stats["p"] == pytest.approx(0.03125)  # exact two-sided signed-rank, n=6
    null = paired_stats([-0.02, 0.02, -0.01, 0.01])
    assert null["low"] < 0 < null["high"]

    frame = _read_results(results_csv)
    rows = {(r["claim"], r["model"]): r for r in claim_rows(frame)}
    pooled = rows[("Stage 1 helps (vs plain)", "eegnet")]
    # fixture: seed 0 deltas +0.05, +0.01; seed 1 -0.05, +0.02; seed 2 +0.02, -0.01
    # pooled: three fits per arm, so three seed means, not six pairs
    window = pooled["window"]
    assert (window["unit"], window["n"], window["n_fits"], window["n_pairs"]) == ("seed", 3, 3, 6)
    assert window["k"] == 2 and window["mean"] == pytest.approx(0.04 / 6)
    # the pair-level numbers of earlier reports are kept, under their own key
    assert pooled["pairs"]["n"] == 6 and pooled["pairs"]["k"] == 4
    within = rows[("Stage 1 helps (vs plain)", "eegvid")]["window"]
    assert (within["unit"], within["n"], within["n_fits"]) == ("subject", 2, 4)
    text = make_report(results_csv, tmp_path).read_text()
    assert "The study's claims on these runs" in text
    (line,) = _line(text, "| bciciv2b | pooled | Stage 1 helps (vs plain) | eegnet |")
    assert "**not held** (interval spans 0)" in line and "3 fits / 3 seeds" in line
    # two subjects are too few clusters for a verdict, however alike their gains
    (line,) = _line(text, "| Stage 1 helps (vs plain) | eegvid | quick |")
    assert "– (2 subjects: too few)" in line and "4 fits / 2 subjects" in line
    assert "pair-level (earlier reports)" in text


def test_holm_adjusts_for_the_family_and_keeps_the_order():
    from skeegvid.evaluation.claims import holm

    # sorted p 0.01, 0.02, 0.04 -> x3, x2, x1 = 0.03, 0.04, 0.04 (running max)
    adjusted = holm([0.04, 0.01, np.nan, 0.02])
    np.testing.assert_allclose(adjusted[[0, 1, 3]], [0.04, 0.03, 0.04])
    assert np.isnan(adjusted[2])  # NaN is not a test and does not enlarge the family
    np.testing.assert_allclose(holm([0.5, 0.6]), [1.0, 1.0])  # capped at 1
    assert holm([]).shape == (0,)


def test_a_claim_held_by_its_interval_but_not_after_holm_is_marked():
    from skeegvid.evaluation.claims import _verdict

    held = {"n": 12, "low": 0.001, "high": 0.01, "p": 0.03, "p_holm": 0.09}
    assert _verdict(held) == "**held** (not after Holm)"
    assert _verdict({**held, "p_holm": 0.01}) == "**held**"
    assert _verdict({**held, "p_holm": float("nan")}) == "**held** (not after Holm)"
    # no Holm p: the raw p decides, and a missing value never reads as significant
    no_holm = {k: v for k, v in held.items() if k != "p_holm"}
    assert _verdict(no_holm) == "**held**"
    assert _verdict({**no_holm, "p": 0.2}) == "**not held** (interval above 0, t-test p ≥ 0.05)"
    assert _verdict({**no_holm, "p": float("nan")}) == (
        "**not held** (interval above 0, t-test p ≥ 0.05)"
    )
    # an interval the unadjusted t-test does not support says so, whatever Holm says
    assert _verdict({**held, "p": 0.09, "p_holm": 0.09}).startswith("**not held** (interval above")
    opposite = {"n": 12, "low": -0.02, "high": -0.01, "p": 0.01, "p_holm": 0.02}
    assert _verdict(opposite) == "**not held** (opposite)"
    # an interval below 0 that the t-test does not support says so too
    assert _verdict({**opposite, "p_holm": 0.3}) == "**not held** (opposite; not after Holm)"
    assert _verdict({**opposite, "p": 0.08, "p_holm": 0.3}) == (
        "**not held** (interval below 0, t-test p ≥ 0.05)"
    )
    # one pair is a point, not an interval: no verdict either way
    assert _verdict({**opposite, "n": 1, "low": -0.01, "high": -0.01}) == "– (1 pair: too few)"
    assert _verdict({**held, "n": 2}) == "– (2 pairs: too few)"


def test_training_table_counts_the_runs_whose_stage1_kept_its_first_epoch():
    import pandas as pd

    from skeegvid.evaluation.report_tables import training_section

    def run(seed, pretrain, s1_best):
        return {
            "dataset": "bciciv2b",
            "protocol": "pooled",
            "model": "deep4",
            "pretrain": pretrain,
            "seed": seed,
            "subject": "all",
            "stage1_epochs": np.nan if s1_best is None else 11.0,
            "stage1_best_epoch": np.nan if s1_best is None else float(s1_best),
            "stage2_epochs": 30,
            "stage2_best_epoch": 28,
            "hit_max_epochs": False,
            "lambda_cls": "0.1" if pretrain == "yes" else "-",
            "predictor": "rope" if pretrain == "yes" else "-",
            "objective": "full" if pretrain == "yes" else "-",
        }

    frame = pd.DataFrame([run(0, "yes", 1), run(1, "yes", 8), run(2, "yes", 1), run(0, "no", None)])
    table = "\n".join(training_section(frame))
    assert "S1 restored epoch 1" in table
    tlp = next(line for line in table.splitlines() if "| deep4 | yes |" in line)
    assert "| 2 of 3 |" in tlp
    plain = next(line for line in table.splitlines() if "| deep4 | no |" in line)
    assert "| – |" in plain


def test_a_subjectwise_seed_with_missing_folds_stays_out_of_the_mean(results_csv, tmp_path):
    import pandas as pd

    from .conftest import _row

    frame = pd.read_csv(results_csv)
    # seed 2 of the within-subject grid has run one of its two subjects so far,
    # far below the others: averaging it would drag the arm's mean down
    extra = [_row("within", "eegvid", arm, 2, "1", 0.40, 0.40) for arm in ("no", "yes")]
    path = tmp_path / "partial.csv"
    pd.concat([frame, pd.DataFrame(extra)], ignore_index=True).to_csv(path, index=False)
    text = make_report(path, tmp_path / "report").read_text()
    (tlp,) = _line(text, "| eegvid | yes |")
    assert "| 2 × 2 subj. (not in the mean: seed 2, 1 subj.) |" in tlp
    assert "66.00 ± 0.00" in tlp
    # the Stage 1 change table and the figure's bars treat it the same way:
    # seed 2's change (0 points) is listed, marked, and not averaged in
    change = text.split("### Stage 1 change")[-1]
    (row,) = _line(change, "| eegvid | λ=0.1, rope | quick |")
    assert "+6.00 ± 0.00" in row and "| 2 of 2 |" in row
    assert "+6.00, +6.00, (+0.00, seed 2: 1 subj., not in the mean)" in row
    # a complete grid reads as before
    (plain,) = _line(make_report(results_csv, tmp_path / "full").read_text(), "| eegvid | no |")
    assert "| 2 × 2 subj. |" in plain and "60.00 ± 0.00" in plain


def test_loso_statistics_count_a_subjects_seeds_once(tmp_path):
    """Many seeds of few subjects: a small pair-level p, but two clusters: no verdict."""
    import pandas as pd

    from skeegvid.evaluation.claims import claim_rows, verdict

    from .conftest import _row

    rows = []
    for seed in range(10):
        for subject, gain in (("1", 0.03), ("2", 0.02)):
            rows.append(_row("loso", "eegnet", "no", seed, subject, 0.60, 0.60))
            rows.append(_row("loso", "eegnet", "yes", seed, subject, 0.60 + gain, 0.60))
    frame = pd.DataFrame(rows)
    (claim,) = [r for r in claim_rows(frame) if r["claim"] == "Stage 1 helps (vs plain)"]
    assert claim["pairs"]["n"] == 20 and claim["pairs"]["p"] < 0.001
    window = claim["window"]
    assert (window["n"], window["k"], window["n_fits"]) == (2, 2, 20)
    assert window["mean"] == pytest.approx(0.025)
    assert window["p_wilcoxon"] == pytest.approx(0.5)  # two subjects: the smallest exact p
    assert verdict(window) == "– (2 subjects: too few)"


def test_unlabeled_table_keeps_a_loso_seed_with_missing_folds_out_of_the_mean():
    import pandas as pd

    from skeegvid.evaluation.unlabeled_report import unlabeled_section

    from .conftest import _row

    rows = []
    for seed, subjects in ((0, "123"), (1, "123"), (2, "1")):
        for subject in subjects:
            for pretrain, data, win in (("no", "train", 0.6), ("yes", "train+test", 0.7)):
                win = 0.3 if seed == 2 else win  # seed 2's one fold is much worse
                rows.append(
                    _row(
                        "loso",
                        "eegnet",
                        pretrain,
                        seed,
                        subject,
                        win,
                        win,
                        stage1_data=data,
                        label_fraction="1",
                        objective="full",
                    )
                )
    text = "\n".join(unlabeled_section(pd.DataFrame(rows)))
    (line,) = [ln for ln in text.splitlines() if "| eegnet | yes + test EEG |" in ln]
    assert "| 2 (+1 with missing folds, not in the mean) | 70.00 ± 0.00 |" in line
    # its one fold still enters the paired comparison, judged over subjects
    (pair,) = [ln for ln in text.splitlines() if "TLP + test EEG vs plain" in ln]
    assert "7 fits / 3 subjects" in pair


def test_an_arm_whose_only_seed_is_partial_has_no_mean():
    import pandas as pd

    from skeegvid.evaluation.unlabeled_report import unlabeled_section

    from .conftest import _row

    # the reference arms hold all three folds of two seeds; the new arm has run
    # one fold (a hard subject) of its first seed: its own most complete seed
    # is that partial one, which must not pass for a complete seed
    rows = [
        _row(
            "loso",
            "eegnet",
            arm,
            seed,
            subject,
            0.6,
            0.6,
            stage1_data="train",
            label_fraction="1",
            objective="full",
        )
        for arm in ("no", "yes")
        for seed in (0, 1)
        for subject in "123"
    ]
    rows.append(
        _row(
            "loso",
            "eegnet",
            "yes",
            0,
            "1",
            0.4,
            0.4,
            stage1_data="train+test",
            label_fraction="1",
            objective="full",
        )
    )
    # a pooled grid in the same file keeps its own (subject "all") rows
    rows += [
        _row(
            "pooled",
            "eegnet",
            arm,
            0,
            subject,
            0.7,
            0.7,
            stage1_data=data,
            label_fraction="1",
            objective="full",
        )
        for arm, data in (("no", "train"), ("yes", "train"), ("yes", "train+test"))
        for subject in ("all", "1")
    ]
    text = "\n".join(unlabeled_section(pd.DataFrame(rows)))
    (line,) = [
        ln for ln in text.splitlines() if "| loso | quick | 100 % | eegnet | yes + test EEG |" in ln
    ]
    assert "| 0 (+1 with missing folds, not in the mean) | – |" in line
    (line,) = _line(text, "| loso | quick | 100 % | eegnet | yes |")
    assert "| 2 | 60.00 ± 0.00 |" in line
    (line,) = [
        ln
        for ln in text.splitlines()
        if "| pooled | quick | 100 % | eegnet | yes + test EEG |" in ln
    ]
    assert "| 1 | 70.00 |" in line
    # its one fold still enters the paired comparison
    (pair,) = [
        ln
        for ln in text.splitlines()
        if "| loso | quick | TLP + test EEG vs TLP (train only)" in ln
    ]
    assert "-20.00" in pair and "1 fit / 1 subject" in pair and "0/1 |" in pair


def test_a_main_report_arm_whose_only_seed_is_partial_has_no_mean(results_csv, tmp_path):
    import pandas as pd

    from .conftest import _row

    frame = pd.read_csv(results_csv)
    # a second backbone of the within-subject grid has run one of the two
    # subjects of its first seed: its own most complete seed is that partial
    # one, which must not pass for a complete seed in the accuracy table, the
    # Stage 1 change table or the figure
    extra = [_row("within", "shallow", arm, 0, "1", 0.40, 0.40) for arm in ("no", "yes")]
    extra[1]["window_accuracy"] = 0.20
    path = tmp_path / "partial.csv"
    pd.concat([frame, pd.DataFrame(extra)], ignore_index=True).to_csv(path, index=False)
    text = make_report(path, tmp_path / "report").read_text()
    (plain,) = _line(text, "| shallow | no |")
    assert "| 0 × 2 subj. (not in the mean: seed 0, 1 subj.) | – | – |" in plain
    # the complete arms of the same protocol read as before
    (tlp,) = _line(text, "| eegvid | yes |")
    assert "| 2 × 2 subj. | 66.00 ± 0.00 |" in tlp
    # Stage 1 change: the fold's change (-20 points) is listed, not averaged,
    # but it still enters the (seed, subject) pair count
    change = text.split("### Stage 1 change")[-1].split("\n## ")[0]
    (row,) = _line(change, "| shallow | λ=0.1, rope |")
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[3] == "–" and cells[7] == "0 of 1"
    assert cells[10] == "(-20.00, seed 0: 1 subj., not in the mean)"
    assert (tmp_path / "report" / "gains.png").read_bytes()[:4] == b"\x89PNG"
    # the figure: shallow gets a tick but no bar; the complete arm keeps its two
    panels = gain_bars(_paired(_load(path), "seed"))
    (panel,) = [bars for title, bars in panels if "within" in title]
    by_model = {entry["model"]: entry for entry in panel}
    assert len(by_model["shallow"]["window"]) == 0 and len(by_model["shallow"]["trial"]) == 0
    assert len(by_model["eegvid"]["window"]) == 2
