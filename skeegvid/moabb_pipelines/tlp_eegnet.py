"""TLP-EEGNet: Stage 1 (task-guided latent prediction) on EEGNet, then fine-tuning.

skeegvid's preprocessing (non-finite repair, clipping, 0.5-45 Hz band-pass,
smoothing) is inside the pipeline; 1-s windows at 250 Hz. Epoch budget:
``$SKEEGVID_MOABB_MAX_EPOCHS`` (see skeegvid.moabb_benchmark).
"""

from skeegvid.moabb_benchmark import make_network_pipeline

PIPELINE = {
    "name": "TLP-EEGNet",
    "paradigms": ["LeftRightImagery", "MotorImagery"],
    "pipeline": make_network_pipeline("eegnet", pretrain=True),
}
