"""EEGNet: the matched plain baseline of TLP-EEGNet (same code path, no Stage 1).

skeegvid's preprocessing is inside the pipeline; 1-s windows at 250 Hz. Epoch
budget: ``$SKEEGVID_MOABB_MAX_EPOCHS`` (see skeegvid.moabb_benchmark).
"""

from skeegvid.moabb_benchmark import make_network_pipeline

PIPELINE = {
    "name": "EEGNet",
    "paradigms": ["LeftRightImagery", "MotorImagery"],
    "pipeline": make_network_pipeline("eegnet", pretrain=False),
}
