"""Torch modules of skeegvid: encoder, intent branch, predictors, EMA target and losses."""

from .._runtime import install_warning_filters as _install_warning_filters

_install_warning_filters()  # before braindecode is imported (skeegvid._runtime)
