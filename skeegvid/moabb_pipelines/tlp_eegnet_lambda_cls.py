"""TLP-EEGNet with MOABB's grid search over Stage 1's weak-label weight lambda_cls.

MOABB wraps the pipeline in GridSearchCV over ``param_grid`` (inner
cross-validation on each training fold). Epoch budget:
``$SKEEGVID_MOABB_MAX_EPOCHS`` (see skeegvid.moabb_benchmark).

MOABB files results under a hash of the pipeline's repr, so two pipelines
with the same parameters share one result: this one starts from
``lambda_cls=1.0`` (the grid sets it anyway), not TLP-EEGNet's 0.1.
"""

from skeegvid.moabb_benchmark import make_network_pipeline

PIPELINE = {
    "name": "TLP-EEGNet-grid",
    "paradigms": ["LeftRightImagery", "MotorImagery"],
    "pipeline": make_network_pipeline("eegnet", pretrain=True, lambda_cls=1.0),
    "param_grid": {"classifier__pretrain__lambda_cls": [0.1, 1.0]},
}
