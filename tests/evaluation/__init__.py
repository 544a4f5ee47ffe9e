"""Tests of :mod:`skeegvid.evaluation`, one file per module."""
