"""The package :mod:`skeegvid.preprocessing` keeps its public names."""

from __future__ import annotations

import importlib

import pytest

import skeegvid
import skeegvid.preprocessing as prep

PUBLIC = {
    "BandPassFilter": "filtering",
    "ChannelStandardizer": "standardization",
    "NonFiniteRepair": "cleaning",
    "NonFiniteWarning": "cleaning",
    "RobustClipper": "cleaning",
    "ShortTrialWarning": "filtering",
    "Smoother": "filtering",
    "make_preprocessing": "pipeline",
}


def test_all_lists_the_public_names():
    assert sorted(prep.__all__) == sorted(PUBLIC)


@pytest.mark.parametrize("name", sorted(PUBLIC))
def test_public_names_are_reexported_from_their_module(name):
    module = importlib.import_module(f"skeegvid.preprocessing.{PUBLIC[name]}")
    assert getattr(prep, name) is getattr(module, name)


def test_top_level_lazy_name():
    assert skeegvid.make_preprocessing is prep.make_preprocessing
