"""Torch modules of skeegvid: encoder, intent branch, predictors, EMA target and losses."""
