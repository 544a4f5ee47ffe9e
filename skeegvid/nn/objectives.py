"""The Stage 1 and Stage 2 objectives as criterion modules (method §5, §6).

A criterion takes the module's output dict and the labels and returns a
dict: ``"loss"`` (what is optimised) and every term on its own, so that the
training history logs each of them.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from .diagnostics import latent_diagnostics
from .losses import (
    coordinate_loss,
    decorrelation_loss,
    keep_loss,
    latent_prediction_loss,
    variance_loss,
)

__all__ = ["STAGE1_TERMS", "UNLABELED_TERMS", "Stage1Criterion", "Stage2Criterion"]

#: Stage 1 terms logged in the history (``train_<term>``, ``valid_<term>``).
STAGE1_TERMS = [
    "latent_mse",
    "latent_cos",
    "latent_var",
    "latent_cov",
    "latent_nmse",
    "online_var",
    "target_var",
    "online_pr",
    "target_pr",
    "cls",
    "aux_acc",
]
#: The terms logged without labels (``y=None``).
UNLABELED_TERMS = [t for t in STAGE1_TERMS if t not in ("cls", "aux_acc")]


def _check_smoothing(value: float) -> float:
    if not 0.0 <= float(value) < 1.0:
        raise ValueError(f"label_smoothing must be in [0, 1), got {value!r}.")
    return float(value)


def _smoothed_ce(criterion: nn.Module, logits, y, ce: torch.Tensor) -> torch.Tensor:
    """The CE to optimise: label-smoothed in training mode, else ``ce`` itself.

    skorch puts the criterion in eval mode for validation, so the validation
    loss stays the plain CE whatever the smoothing.
    """
    smoothing = getattr(criterion, "label_smoothing", 0.0)  # criteria pickled before it
    if not (smoothing and criterion.training):
        return ce
    return F.cross_entropy(logits, y, label_smoothing=smoothing)


class Stage1Criterion(nn.Module):
    """``L_S1 = l_latent * MSE + l_cos * (1 - cos) + l_var * V + l_cov * R + lambda_cls * CE``.

    ``MSE`` and ``cos`` compare the prediction with the (normalised) EMA
    target; ``V`` (:func:`~skeegvid.nn.losses.variance_loss`) and ``R``
    (:func:`~skeegvid.nn.losses.decorrelation_loss`) keep the online latents
    of the current windows spread over the batch and over their dimensions,
    so that they cannot collapse to a constant that predicts itself; ``CE``
    is the weak label guidance on the auxiliary logits, averaged over the
    labelled contexts only (unlabelled ones, ``y = -1``, feed the latent
    terms alone; a batch without a labelled context has no ``cls`` term).

    Besides the terms, the result holds the detached latent diagnostics of
    :func:`~skeegvid.nn.diagnostics.latent_diagnostics` (scale-free error,
    variance and participation ratio of the online and target latents).

    Parameters
    ----------
    lambda_latent : float, default=1.0
    lambda_cos : float, default=0.1
    lambda_cls : float, default=0.1
        Weight of the weak label guidance; 0 is latent-only prediction.
    lambda_var, lambda_cov : float, default=0.0
        Weights of the variance hinge and the decorrelation term (the
        estimators set their own defaults).
    label_smoothing : float, default=0.0
        Label smoothing of the optimised weak-guidance CE, in training mode
        only; the logged ``cls`` and the validation loss stay the plain CE.
        0 is the paper's objective.
    selection_cls_weight : float, optional
        Weight of the validation ``cls`` in :meth:`selection_score`; None (the
        default) uses ``lambda_cls``, the paper's objective.
    selection_cls_rise : float, default=0.0
        Penalty per unit of validation ``cls`` above its first epoch's value in
        :meth:`selection_score` (so an intent head that memorises the training
        labels loses the checkpoint); 0 is the plain objective.
    """

    def __init__(
        self,
        lambda_latent: float = 1.0,
        lambda_cos: float = 0.1,
        lambda_cls: float = 0.1,
        lambda_var: float = 0.0,
        lambda_cov: float = 0.0,
        label_smoothing: float = 0.0,
        selection_cls_weight: float | None = None,
        selection_cls_rise: float = 0.0,
    ):
        super().__init__()
        self.lambda_latent = lambda_latent
        self.lambda_cos = lambda_cos
        self.lambda_cls = lambda_cls
        self.lambda_var = lambda_var
        self.lambda_cov = lambda_cov
        self.label_smoothing = _check_smoothing(label_smoothing)
        self.selection_cls_weight = selection_cls_weight
        self.selection_cls_rise = selection_cls_rise

    def forward(self, out: dict, y: torch.Tensor) -> dict:
        """Compute the loss and its terms."""
        total, parts = latent_prediction_loss(
            out["s_hat"],
            out["s_target"],
            lambda_latent=self.lambda_latent,
            lambda_cos=self.lambda_cos,
        )
        result = {"latent_mse": parts["latent_mse"], "latent_cos": parts["latent_cos"]}
        online = out.get("s_current")
        if online is not None:
            # Unweighted, they are only logged: no graph to build or to backpropagate.
            with torch.set_grad_enabled(torch.is_grad_enabled() and bool(self.lambda_var)):
                var = variance_loss(online)
            with torch.set_grad_enabled(torch.is_grad_enabled() and bool(self.lambda_cov)):
                cov = decorrelation_loss(online)
            result["latent_var"], result["latent_cov"] = var.detach(), cov.detach()
            if self.lambda_var:
                total = total + self.lambda_var * var
            if self.lambda_cov:
                total = total + self.lambda_cov * cov
            # detached, scale-free diagnostics (logged, never optimised)
            result.update(latent_diagnostics(out["s_hat"], out["s_target"], online))
        aux = out.get("aux_logits")
        labeled = (y >= 0) if (aux is not None and y is not None) else None
        if labeled is not None and bool(labeled.any()):
            # Unlabelled contexts (y = -1) feed only the latent terms; the
            # guidance is the mean over the batch's labelled ones.
            aux, y = aux[labeled], y[labeled]
            ce = F.cross_entropy(aux, y)
            result["cls"] = ce.detach()
            result["aux_acc"] = (aux.argmax(1) == y).float().mean()
            if self.lambda_cls:
                total = total + self.lambda_cls * _smoothed_ce(self, aux, y, ce)
        result["loss"] = total
        return result

    def selection_score(self, terms: dict[str, float]) -> float:
        """The checkpoint-selection score of one epoch from its mean terms.

        The objective with the scale-free ``latent_nmse`` (the error divided by
        the target's batch variance) in place of the raw MSE: comparable
        across epochs whatever the EMA target's scale, and high when the
        targets collapse (their variance goes to 0), where the raw MSE is low.

        ``selection_cls_weight`` replaces ``lambda_cls`` as the weight of the
        ``cls`` term, and ``selection_cls_rise`` adds a penalty on the rise of
        ``cls`` above ``start_cls``, its first epoch's value.

        Parameters
        ----------
        terms : dict
            Epoch means of the terms (keys as in :meth:`forward`'s result),
            and optionally ``start_<term>``, the first epoch's (written by
            :class:`~skeegvid.callbacks.SelectionScore`); missing terms count as 0.

        Returns
        -------
        float
            Lower is better.
        """
        get = lambda key: float(terms.get(key, 0.0) or 0.0)  # noqa: E731
        score = self.lambda_latent * get("latent_nmse") + self.lambda_cos * get("latent_cos")
        score += self.lambda_var * get("latent_var") + self.lambda_cov * get("latent_cov")
        # getattr: criteria pickled before these options existed
        weight = getattr(self, "selection_cls_weight", None)
        score += (self.lambda_cls if weight is None else weight) * get("cls")
        rise = getattr(self, "selection_cls_rise", 0.0)
        if rise and terms.get("start_cls") is not None:
            score += rise * max(0.0, get("cls") - get("start_cls"))
        return score


class Stage2Criterion(nn.Module):
    """``lambda_ce * CE + lambda_coord * L_coord + lambda_keep * L_keep`` (method §6).

    Parameters
    ----------
    lambda_ce : float, default=1.0
    lambda_coord : float, default=0.1
        Used only when ``grid_shape`` is given (cells are the classes).
    lambda_keep : float, default=0.03
        Used only when the module returns the Stage 1 prediction and its
        target (the EEG-VID path, in training).
    grid_shape : (int, int), optional
    label_smoothing : float, default=0.0
        Label smoothing of the optimised CE, in training mode only; the logged
        ``ce`` and the validation loss (what early stopping watches) stay the
        plain CE. 0 is the paper's objective.
    """

    def __init__(
        self,
        lambda_ce: float = 1.0,
        lambda_coord: float = 0.1,
        lambda_keep: float = 0.03,
        grid_shape: tuple[int, int] | None = None,
        label_smoothing: float = 0.0,
    ):
        super().__init__()
        self.lambda_ce = lambda_ce
        self.lambda_coord = lambda_coord
        self.lambda_keep = lambda_keep
        self.grid_shape = grid_shape
        self.label_smoothing = _check_smoothing(label_smoothing)

    def forward(self, out: dict, y: torch.Tensor) -> dict:
        """Compute the loss and its terms."""
        logits = out["logits"]
        ce = F.cross_entropy(logits, y)
        total = self.lambda_ce * _smoothed_ce(self, logits, y, ce)
        result = {"ce": ce.detach(), "acc": (logits.argmax(1) == y).float().mean()}
        if self.grid_shape is not None:
            coord = coordinate_loss(logits, y, self.grid_shape)
            total = total + self.lambda_coord * coord
            result["coord"] = coord.detach()
        if "s_target" in out and "s_hat" in out:
            keep = keep_loss(out["s_hat"], out["s_target"], mask=out["has_target"])
            total = total + self.lambda_keep * keep
            result["keep"] = keep.detach()
        result["loss"] = total
        return result
