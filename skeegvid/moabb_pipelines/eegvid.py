"""EEG-VID: the EEG-VID encoder, Stage 1 then the EEG-VID decoder (Stage 2).

skeegvid's preprocessing is inside the pipeline; 1-s windows at 250 Hz. Epoch
budget: ``$SKEEGVID_MOABB_MAX_EPOCHS`` (see skeegvid.moabb_benchmark).
"""

from skeegvid.moabb_benchmark import make_network_pipeline

PIPELINE = {
    "name": "EEG-VID",
    "paradigms": ["LeftRightImagery", "MotorImagery"],
    "pipeline": make_network_pipeline("eegvid", pretrain=True),
}
