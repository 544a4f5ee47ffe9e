"""The EEG-VID study's published numbers (method §11), read from package data.

The numbers live in ``skeegvid/evaluation/study_results.json`` (window-level
accuracies in %, and the Stage 1 gains in points), not in code; this module
reads them once with :mod:`importlib.resources` and answers the report's
questions: :func:`study_reference` (the number for a table cell) and
:func:`study_gain` (the study's Stage 1 gain for a backbone).
"""

from __future__ import annotations

import json
from importlib.resources import files

__all__ = [
    "STUDY_POOLED",
    "STUDY_POOLED_GAIN",
    "STUDY_SUBJECTWISE",
    "load_study_results",
    "study_gain",
    "study_reference",
]


def load_study_results() -> dict:
    """The parsed ``study_results.json`` (package data of :mod:`skeegvid.evaluation`).

    Returns
    -------
    dict
        Keys ``dataset_family`` (dataset name -> ``"2a"``/``"2b"``),
        ``pooled_accuracy``, ``pooled_gain`` and ``subjectwise`` (lists of
        records).
    """
    text = files("skeegvid.evaluation").joinpath("study_results.json").read_text("utf-8")
    return json.loads(text)


_DATA = load_study_results()

#: The study's pooled cross-session window accuracy (method §11): (family, model, pretrain)
#: -> (mean, sd) in %.
STUDY_POOLED: dict[tuple[str, str, str], tuple[float, float]] = {
    (r["family"], r["model"], r["pretrain"]): (r["mean"], r["sd"]) for r in _DATA["pooled_accuracy"]
}
#: The study's pooled Stage 1 gains (window-level points, method §11): (family, model) -> gain.
STUDY_POOLED_GAIN: dict[tuple[str, str], float] = {
    (r["family"], r["model"]): r["gain"] for r in _DATA["pooled_gain"]
}
#: Subject-wise TLP accuracy and gain vs the plain backbone: (family, protocol, model)
#: -> (accuracy, gain).
STUDY_SUBJECTWISE: dict[tuple[str, str, str], tuple[float, float]] = {
    (r["family"], r["protocol"], r["model"]): (r["tlp_accuracy"], r["gain"])
    for r in _DATA["subjectwise"]
}
#: Dataset name -> the study's dataset family (``"2a"`` or ``"2b"``).
_FAMILY: dict[str, str] = dict(_DATA["dataset_family"])


def study_reference(dataset: str, protocol: str, model: str, pretrain: str) -> str:
    """The study's window-level number for a table cell, as text ('' if none).

    Parameters
    ----------
    dataset : str
        Dataset name (``"bciciv2b"``, ``"BNCI2014_004"``, ...).
    protocol : {"pooled", "within", "loso"}
    model : str
        Benchmark model name.
    pretrain : {"yes", "no", "n/a"}

    Returns
    -------
    str
        ``"mean ± sd"``, or a value derived from the plain backbone and the
        gain, written ``"a (= b + g)"`` / ``"a (= b - g)"``.
    """
    fam = _FAMILY.get(dataset)
    if fam is None:
        return ""
    if protocol == "pooled":
        if (fam, model, pretrain) in STUDY_POOLED:
            mean, sd = STUDY_POOLED[fam, model, pretrain]
            return f"{mean:.2f} ± {sd:.2f}"
        if pretrain == "yes" and (fam, model, "no") in STUDY_POOLED:
            base = STUDY_POOLED[fam, model, "no"][0]
            gain = STUDY_POOLED_GAIN[fam, model]
            return f"{base + gain:.2f} (= {base:.2f} + {gain:.2f})"
        return ""
    if (fam, protocol, model) in STUDY_SUBJECTWISE:
        tlp, gain = STUDY_SUBJECTWISE[fam, protocol, model]
        return f"{tlp:.2f}" if pretrain == "yes" else f"{tlp - gain:.2f} (= {tlp:.2f} - {gain:.2f})"
    return ""


def study_gain(dataset: str, protocol: str, model: str) -> float | None:
    """The study's Stage 1 gain (points) for a backbone and protocol, or None.

    Parameters
    ----------
    dataset : str
    protocol : {"pooled", "within", "loso"}
    model : str

    Returns
    -------
    float or None
    """
    fam = _FAMILY.get(dataset)
    if protocol == "pooled":
        return STUDY_POOLED_GAIN.get((fam, model))
    ref = STUDY_SUBJECTWISE.get((fam, protocol, model))
    return None if ref is None else ref[1]
