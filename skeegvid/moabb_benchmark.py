"""skeegvid's pipelines for :func:`moabb.benchmark`, and the one setting they read.

The folder :func:`pipelines_folder` (``skeegvid/moabb_pipelines/``, shipped
with the package) holds pipeline files in MOABB's format: ``.py`` files that
define ``PIPELINE = {"name", "paradigms", "pipeline"[, "param_grid"]}`` (not
``.yml``, which MOABB opens under a lock file written beside it: that fails in
a read-only install). Run them all with::

    import moabb
    from skeegvid.moabb_benchmark import pipelines_folder

    moabb.benchmark(pipelines=str(pipelines_folder()), evaluations=["WithinSession"],
                    include_datasets=["BNCI2014-004"], results="./results", output="./out")

Every network pipeline takes its epoch budget from :func:`max_epochs`, which
reads the environment variable ``SKEEGVID_MOABB_MAX_EPOCHS`` (default
:data:`DEFAULT_MAX_EPOCHS`), so a tiny test and a real run differ in that one
setting. The pipelines expect trials at :data:`PIPELINE_SFREQ` (250 Hz: BCI
IV-2a/2b, ``BNCI2014_001`` / ``BNCI2014_004``); for a dataset at another rate,
pass ``contexts=str(contexts_file())``, which makes MOABB resample to 250 Hz.

MOABB's ``benchmark`` only runs datasets it knows (its registry, plus
``FakeDataset`` instances): :func:`register_dataset` adds a local one, such as
:class:`skeegvid.datasets.BCIIV2bLocal`.
"""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

__all__ = [
    "DEFAULT_MAX_EPOCHS",
    "MAX_EPOCHS_ENV",
    "PIPELINE_SFREQ",
    "contexts_file",
    "make_network_pipeline",
    "max_epochs",
    "pipelines_folder",
    "register_dataset",
]

#: Environment variable holding the epoch budget of every shipped network pipeline.
MAX_EPOCHS_ENV = "SKEEGVID_MOABB_MAX_EPOCHS"
#: Epochs per stage when the variable is unset (skeegvid's "cpu" budget; early
#: stopping with patience 10 on a validation split ends most fits sooner).
DEFAULT_MAX_EPOCHS = 150
#: Sampling rate the pipelines are built for (1-s windows of 250 samples).
PIPELINE_SFREQ = 250.0
#: Early-stopping patience (epochs), capped at the budget.
PATIENCE = 10


def max_epochs() -> int:
    """The epoch budget of the shipped pipelines: ``$SKEEGVID_MOABB_MAX_EPOCHS`` or 150.

    Returns
    -------
    int
        Epochs per stage (Stage 1 and Stage 2 each).

    Raises
    ------
    ValueError
        If the variable is set to anything but a positive integer.
    """
    value = os.environ.get(MAX_EPOCHS_ENV, "").strip()
    if not value:
        return DEFAULT_MAX_EPOCHS
    try:
        epochs = int(value)
    except ValueError:
        epochs = 0
    if epochs < 1:
        raise ValueError(f"{MAX_EPOCHS_ENV} must be a positive integer, got {value!r}.")
    return epochs


def make_network_pipeline(model: str, *, pretrain: bool, **params):
    """One shipped network pipeline: skeegvid's preprocessing, then the decoder.

    Parameters
    ----------
    model : {"eegnet", "eegvid", "shallow", "deep4", "conformer"}
        The backbone (see :data:`skeegvid.evaluation.grid.NETWORKS`).
    pretrain : bool
        Stage 1 first (TLP-/EEG-VID) or the plain backbone.
    **params
        Passed to :func:`skeegvid.evaluation.grid.make_estimator` (e.g.
        ``lambda_cls``).

    Returns
    -------
    sklearn.pipeline.Pipeline
        Steps ``"preprocessing"`` and ``"classifier"``; with ``pretrain`` the
        Stage 1 weight is ``classifier__pretrain__lambda_cls``.
    """
    from .evaluation.grid import make_estimator

    epochs = max_epochs()
    return make_estimator(
        model,
        pretrain=pretrain,
        seed=0,
        sfreq=PIPELINE_SFREQ,
        budget="cpu",
        max_epochs=epochs,
        patience=min(PATIENCE, epochs),
        **params,
    )


def pipelines_folder() -> Path:
    """The folder of shipped pipeline files, for ``moabb.benchmark(pipelines=...)``.

    Returns
    -------
    pathlib.Path
    """
    return Path(str(resources.files("skeegvid") / "moabb_pipelines"))


def contexts_file() -> Path:
    """A ``contexts`` file for ``moabb.benchmark`` that resamples every paradigm to 250 Hz.

    Returns
    -------
    pathlib.Path
        ``contexts.yaml`` in :func:`pipelines_folder` (``.yaml``, so MOABB does not
        read it as a pipeline).
    """
    return pipelines_folder() / "contexts.yaml"


def register_dataset(dataset_class: type) -> None:
    """Let :func:`moabb.benchmark` run a dataset MOABB does not list (e.g. a local one).

    ``benchmark`` builds each paradigm's datasets from MOABB's registry,
    calling each class without arguments, and keeps those named in
    ``include_datasets``. This adds ``dataset_class`` to that registry (once).

    Parameters
    ----------
    dataset_class : type
        A :class:`moabb.datasets.base.BaseDataset` subclass whose constructor
        needs no arguments (subclass it to fix paths or subjects).

    Returns
    -------
    None
    """
    from moabb.datasets import utils
    from moabb.datasets.base import BaseDataset

    if not (isinstance(dataset_class, type) and issubclass(dataset_class, BaseDataset)):
        raise TypeError(f"register_dataset takes a BaseDataset subclass, got {dataset_class!r}.")
    if not utils.dataset_list:
        utils.dataset_search()  # fills MOABB's registry first, as benchmark would
    if dataset_class not in utils.dataset_list:
        utils.dataset_list.append(dataset_class)
