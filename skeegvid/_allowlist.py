"""What a safe-format file may name: an exact allow-list, in the manner of ``skops.io``.

A file names classes and functions by their *defining* ``module`` and
``qualname``. A reference is accepted only when

* ``module.qualname`` is on the list for its role (or the caller trusts it:
  ``load(path, trusted=[...])``); nothing is imported before every reference of
  the file has passed this check;
* it is well formed: dotted identifiers, no dunder module part, no private or
  dunder attribute in the qualname;
* the object found has that very ``__module__`` and ``__qualname__`` (no
  re-exports, no walk through a module: ``numpy.f2py`` + ``subprocess.Popen``
  names ``subprocess.Popen``, which is not listed).

Roles: :data:`CONSTRUCT` classes may be instantiated from the file's parameters
(estimators, transformers, callbacks: their ``__init__`` only stores them);
:data:`REFERENCE` classes may appear as values and are never called by the
loader (backbones, optimizers, losses, schedulers); :data:`FUNCTIONS` are the
functions a file may hold. braindecode models are accepted as references when
they are in skeegvid's backbone registry (:mod:`skeegvid.nn.registry`).

Left out on purpose: callbacks and segmenters that read or write files given
by their parameters (skorch's ``Checkpoint``, ``TrainEndCheckpoint``,
``LoadInitState``, skeegvid's ``TrainingCheckpoint``, ``SAMSegmenter``): a
file could point them at any path. Trust them per load with ``trusted=``.
"""

from __future__ import annotations

import importlib
import re
import types
from collections.abc import Iterable

__all__ = ["CONSTRUCT", "FUNCTIONS", "REFERENCE", "ref_name", "resolve", "untrusted"]

_SKEEGVID = (
    "skeegvid.classifier.EEGVIDClassifier",
    "skeegvid.pretrain.TLPPretrainer",
    "skeegvid.selection.selector.CandidateSelector",
    "skeegvid.selection.segmenters.ClassicalSegmenter",
    "skeegvid.pipeline.WindowPipeline",
    "skeegvid.preprocessing.cleaning.NonFiniteRepair",
    "skeegvid.preprocessing.cleaning.RobustClipper",
    "skeegvid.preprocessing.filtering.BandPassFilter",
    "skeegvid.preprocessing.filtering.Smoother",
    "skeegvid.preprocessing.standardization.ChannelStandardizer",
    "skeegvid.online.training.CausalBandPass",  # make_preprocessing(causal=True)
    "skeegvid.evaluation.baselines.WindowedClassifier",
    "skeegvid.callbacks.EMAUpdate",
    "skeegvid.callbacks.SelectionScore",
    "skeegvid.callbacks.CriterionOptions",
    "skeegvid.nn.augment.AugmentBatches",
    "skeegvid.progress.EpochProgress",
)
_SKLEARN = (
    "sklearn.pipeline.Pipeline",
    "sklearn.preprocessing._function_transformer.FunctionTransformer",
    "sklearn.preprocessing._data.StandardScaler",
    "sklearn.frozen._frozen.FrozenEstimator",
    "sklearn.linear_model._logistic.LogisticRegression",
    "sklearn.discriminant_analysis.LinearDiscriminantAnalysis",
)
_SKORCH = (
    "skorch.callbacks.training.EarlyStopping",
    "skorch.callbacks.scoring.EpochScoring",
    "skorch.callbacks.scoring.BatchScoring",
    "skorch.callbacks.scoring.PassthroughScoring",
    "skorch.callbacks.logging.EpochTimer",
    "skorch.callbacks.logging.PrintLog",
    "skorch.callbacks.logging.ProgressBar",
    "skorch.callbacks.regularization.GradientNormClipping",
    "skorch.callbacks.lr_scheduler.LRScheduler",
    "skorch.callbacks.lr_scheduler.WarmRestartLR",
)
#: Classes a file may instantiate from its parameters.
CONSTRUCT = frozenset(_SKEEGVID + _SKLEARN + _SKORCH)

_OPTIMIZERS = ("adam.Adam", "adamw.AdamW", "sgd.SGD", "rmsprop.RMSprop", "adagrad.Adagrad")
_OPTIMIZERS += ("adamax.Adamax", "nadam.NAdam", "radam.RAdam")
_LOSSES = ("CrossEntropyLoss", "NLLLoss", "BCEWithLogitsLoss", "MSELoss", "L1Loss")
_LOSSES += ("SmoothL1Loss", "HuberLoss", "KLDivLoss")
_SCHEDULERS = ("StepLR", "MultiStepLR", "ExponentialLR", "CosineAnnealingLR", "LinearLR")
_SCHEDULERS += ("ReduceLROnPlateau", "OneCycleLR", "CyclicLR", "CosineAnnealingWarmRestarts")
_SCHEDULERS += ("ConstantLR", "PolynomialLR")
#: Classes a file may name as values (never called by the loader). braindecode
#: models of the backbone registry are accepted too (checked after import).
REFERENCE = frozenset(
    ("skeegvid.nn.encoder.EEGVIDEncoder",)
    + tuple(f"torch.optim.{name}" for name in _OPTIMIZERS)
    + tuple(f"torch.nn.modules.loss.{name}" for name in _LOSSES)
    + tuple(f"torch.optim.lr_scheduler.{name}" for name in _SCHEDULERS)
)
#: Functions a file may hold (skorch's ``PrintLog(sink=print)``).
FUNCTIONS = frozenset({"builtins.print"})
_BRAINDECODE = "braindecode.models."
_ROLES = {"object": CONSTRUCT, "class": REFERENCE, "function": FUNCTIONS}
_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


def ref_name(module: str, qualname: str) -> str:
    """``module.qualname``, the name a reference is trusted by."""
    return f"{module}.{qualname}"


def _check_form(module, qualname) -> None:
    if not isinstance(module, str) or not isinstance(qualname, str):
        raise ValueError(
            f"A reference must name a module and a qualname (strings), got "
            f"{module!r}, {qualname!r}."
        )
    mod_parts, qual_parts = module.split("."), qualname.split(".")
    bad = (
        len(module) > 200
        or len(qualname) > 200
        or not all(_IDENT.match(p) and not p.startswith("__") for p in mod_parts)
        or not all(_IDENT.match(p) and not p.startswith("_") for p in qual_parts)
    )
    if bad:
        raise ValueError(
            f"The file names {module[:200]!r}.{qualname[:200]!r}: not a plain module and public "
            "name (dunder and private names are refused)."
        )


def _is_braindecode_model(module: str, qualname: str) -> bool:
    return module.startswith(_BRAINDECODE) and "." not in qualname


def _trusted_names(trusted: Iterable | None) -> set[str]:
    names = set()
    for item in trusted or ():
        if isinstance(item, str):
            names.add(item)
        elif hasattr(item, "__module__") and hasattr(item, "__qualname__"):
            names.add(ref_name(item.__module__, item.__qualname__))
        else:
            raise TypeError(f"trusted must hold names or classes/functions, got {item!r}.")
    return names


def untrusted(refs: Iterable[tuple[str, str, str]], trusted: Iterable | None = None) -> list[str]:
    """Names of ``refs`` (``(role, module, qualname)``) that are not trusted in their role.

    Raises ValueError on a malformed reference. Imports nothing.
    """
    extra = _trusted_names(trusted)
    out = set()
    for role, module, qualname in refs:
        _check_form(module, qualname)
        name = ref_name(module, qualname)
        if name in extra or name in _ROLES[role]:
            continue
        if role == "class" and _is_braindecode_model(module, qualname):
            continue  # checked against the registry when resolved
        out.add(name)
    return sorted(out)


def resolve(role: str, module: str, qualname: str, trusted: Iterable | None = None):
    """The object a trusted reference names, after checking it is exactly that object.

    Raises
    ------
    ValueError
        If the reference is malformed, untrusted in its role, or does not name
        the object it resolves to.
    """
    if untrusted([(role, module, qualname)], trusted):
        raise ValueError(f"{ref_name(module, qualname)} is not trusted; refusing to import it.")
    name = ref_name(module, qualname)
    if (
        role == "class"
        and _is_braindecode_model(module, qualname)
        and name not in (_ROLES[role] | _trusted_names(trusted))
    ):
        return _braindecode_model(module, qualname)
    obj = importlib.import_module(module)
    for part in qualname.split("."):
        if isinstance(obj, types.ModuleType) and obj.__name__ != module:
            raise ValueError(f"{name} walks through the module {obj.__name__}; refused.")
        obj = getattr(obj, part, None)
    if getattr(obj, "__module__", None) != module or getattr(obj, "__qualname__", None) != qualname:
        raise ValueError(f"{name} does not name its own definition (a re-export?); refused.")
    if role == "function":
        if isinstance(obj, type) or not isinstance(
            obj, (types.FunctionType, types.BuiltinFunctionType)
        ):
            raise ValueError(f"{name} is not a function.")
    elif not isinstance(obj, type):
        raise ValueError(f"{name} is not a class.")
    return obj


def _braindecode_model(module: str, qualname: str) -> type:
    from .nn.registry import _braindecode_models

    for cls in _braindecode_models().values():
        if cls.__module__ == module and cls.__qualname__ == qualname:
            return cls
    raise ValueError(
        f"{ref_name(module, qualname)} is not a braindecode model of skeegvid's backbone "
        "registry; refused."
    )
