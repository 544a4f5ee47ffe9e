"""TS+LR, the classical anchor (MOABB's own TSLR pipeline, with a band-pass inside).

8-30 Hz band-pass at 250 Hz, OAS covariances, Riemannian tangent space,
logistic regression. No training epochs, so no epoch budget. (A ``.py`` file,
not MOABB's ``.yml``: MOABB opens ``.yml`` files under a lock file written
next to them, which fails in a read-only install.)
"""

from pyriemann.estimation import Covariances
from pyriemann.tangentspace import TangentSpace
from sklearn.linear_model import LogisticRegression
from sklearn.pipeline import make_pipeline

from skeegvid.preprocessing import BandPassFilter

PIPELINE = {
    "name": "TS+LR",
    "paradigms": ["LeftRightImagery", "MotorImagery"],
    "pipeline": make_pipeline(
        BandPassFilter(sfreq=250.0, l_freq=8.0, h_freq=30.0),
        Covariances(estimator="oas"),
        TangentSpace(metric="riemann"),
        LogisticRegression(C=1.0, max_iter=1000),
    ),
}
