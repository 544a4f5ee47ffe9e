"""The study's published numbers: package data, and the report's cells."""

from __future__ import annotations

import json
from importlib.resources import files

from skeegvid.evaluation import study
from skeegvid.evaluation.study import (
    STUDY_POOLED,
    STUDY_POOLED_GAIN,
    STUDY_SUBJECTWISE,
    study_gain,
    study_reference,
)


def test_numbers_come_from_the_package_data():
    raw = json.loads(files("skeegvid.evaluation").joinpath("study_results.json").read_text())
    assert raw == study.load_study_results()
    assert len(STUDY_POOLED) == len(raw["pooled_accuracy"]) == 10
    assert len(STUDY_POOLED_GAIN) == 8 and len(STUDY_SUBJECTWISE) == 16
    assert STUDY_POOLED["2b", "eegnet", "no"] == (70.01, 0.19)
    assert STUDY_POOLED_GAIN["2a", "deep4"] == 19.29
    assert STUDY_SUBJECTWISE["2b", "loso", "eegvid"] == (70.69, 5.50)


def test_study_reference_and_gain():
    assert study_reference("bciciv2b", "pooled", "eegvid", "yes") == "75.90 ± 1.23"
    assert study_reference("bciciv2b", "pooled", "eegnet", "yes") == "76.42 (= 70.01 + 6.41)"
    assert study_reference("BNCI2014_001", "within", "deep4", "no") == "51.12 (= 56.71 - 5.59)"
    assert study_reference("BNCI2014_001", "within", "deep4", "yes") == "56.71"
    assert study_reference("bciciv2b", "pooled", "tsrl", "n/a") == ""
    assert study_reference("sim", "pooled", "eegnet", "no") == ""
    assert study_gain("bciciv2b", "pooled", "eegnet") == 6.41
    assert study_gain("bciciv2b", "within", "eegvid") == 6.31
    assert study_gain("sim", "loso", "eegvid") is None
