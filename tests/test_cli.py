import json

import pytest

from skeegvid.cli import build_parser, main


@pytest.mark.parametrize("command", [[], ["demo"], ["simulate"], ["benchmark"]])
def test_every_subcommand_has_help(command, capsys):
    with pytest.raises(SystemExit) as exit_info:
        build_parser().parse_args([*command, "--help"])
    assert exit_info.value.code == 0
    assert "usage: skeegvid" in capsys.readouterr().out


def test_simulate_prints_a_summary(capsys):
    assert main(["simulate", "--days", "2", "--trials-per-day", "48"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["n_trials"] == 96 and summary["channels"] == ["AF7", "AF8", "TP9", "TP10"]


def test_tiny_demo_writes_numbers_and_figures(tmp_path, capsys):
    out = tmp_path / "demo"
    code = main(
        ["demo", "--days", "2", "--trials-per-day", "48", "--epochs", "1", "--out", str(out), "-q"]
    )
    assert code == 0
    results = json.loads((out / "results.json").read_text())
    assert set(results["models"]) == {"EEG-VID w/o Stage 1", "EEG-VID"}
    assert results["models"]["EEG-VID"]["stage1_epochs"] == 1
    assert results["models"]["EEG-VID w/o Stage 1"]["stage1_epochs"] == 0
    assert 0 <= results["selection"]["window_selection_accuracy"] <= 1
    assert results["selection"]["chance"] == pytest.approx(0.25)
    assert (out / "demo.png").stat().st_size > 0 and (out / "selection.png").stat().st_size > 0
    assert "Top-1 window" in capsys.readouterr().out
