"""Loss terms of Stage 1 and Stage 2 (method §5, §6).

Conventions *(ours, where the study writes ``||.||^2``)*: the squared error
is ``F.mse_loss`` with ``reduction="mean"``, i.e. the mean over the batch of
the mean squared error over the ``d`` latent dimensions (a per-dimension
scale, so the weights do not depend on ``d``). The cosine term is the batch
mean of ``1 - cos``. Targets are detached inside (stop-gradient).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

__all__ = [
    "coordinate_loss",
    "decorrelation_loss",
    "keep_loss",
    "latent_prediction_loss",
    "normalize_targets",
    "variance_loss",
]

_COS_EPS = 1e-8


def _check_pair(s_hat: torch.Tensor, s_target: torch.Tensor) -> None:
    if s_hat.ndim != 2 or s_hat.shape != s_target.shape:
        raise ValueError(
            "s_hat and s_target must both have shape (B, d); got "
            f"{tuple(s_hat.shape)} and {tuple(s_target.shape)}."
        )


def latent_prediction_loss(
    s_hat: torch.Tensor,
    s_target: torch.Tensor,
    *,
    lambda_latent: float = 1.0,
    lambda_cos: float = 0.1,
) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """Stage 1 latent term: ``lambda_latent * MSE + lambda_cos * (1 - cos)``.

    Parameters
    ----------
    s_hat : tensor of shape (B, d)
        Predicted next latents.
    s_target : tensor of shape (B, d)
        EMA-target latents; detached here (no gradient flows into them).
    lambda_latent : float, default=1.0
        Weight of the mean squared error.
    lambda_cos : float, default=0.1
        Weight of the cosine term.

    Returns
    -------
    total : scalar tensor
        The weighted sum.
    parts : dict
        ``{"latent_mse": ..., "latent_cos": ...}``, the unweighted terms as
        detached scalar tensors (no device synchronisation).
    """
    _check_pair(s_hat, s_target)
    target = s_target.detach()
    mse = F.mse_loss(s_hat, target)
    cos = (1.0 - F.cosine_similarity(s_hat, target, dim=-1, eps=_COS_EPS)).mean()
    total = lambda_latent * mse + lambda_cos * cos
    return total, {"latent_mse": mse.detach(), "latent_cos": cos.detach()}


def normalize_targets(s_target: torch.Tensor, norm: str | None) -> torch.Tensor:
    """Normalise EMA target latents, as I-JEPA does, so the loss cannot drift in scale.

    Parameters
    ----------
    s_target : tensor of shape (B, d)
    norm : {"layer", None}
        ``"layer"``: each target is standardised over its ``d`` features
        (``F.layer_norm`` without affine parameters), so its mean squared
        value is 1 whatever the EMA encoder's scale; ``None``: raw targets
        (the study's objective, whose raw error grows with the target's
        variance during training).

    Returns
    -------
    tensor of shape (B, d)
    """
    if norm is None:
        return s_target
    if norm != "layer":
        raise ValueError(f"target_norm must be 'layer' or None, got {norm!r}.")
    return F.layer_norm(s_target, s_target.shape[-1:])


def variance_loss(latents: torch.Tensor, *, target_std: float = 1.0) -> torch.Tensor:
    """Hinge on each latent dimension's batch standard deviation (VICReg's variance term).

    ``mean_j relu(target_std - std_j)``: zero once every dimension varies across
    the batch by at least ``target_std``; it grows as the latents collapse toward
    a constant, which a predictor could otherwise forecast trivially.

    Parameters
    ----------
    latents : tensor of shape (B, d)
        Online-encoder latents of the batch.
    target_std : float, default=1.0

    Returns
    -------
    scalar tensor (0 with a graph when ``B < 2``)
    """
    if latents.shape[0] < 2:
        return latents.sum() * 0.0
    std = torch.sqrt(latents.var(dim=0) + 1e-4)
    return F.relu(target_std - std).mean()


def decorrelation_loss(latents: torch.Tensor) -> torch.Tensor:
    """Mean squared off-diagonal correlation of the latent dimensions over the batch.

    A scale-free form of VICReg's covariance term: 0 when the dimensions are
    uncorrelated, 1 when they all carry the same signal (a rank-1 collapse that
    the variance hinge alone does not see).

    Parameters
    ----------
    latents : tensor of shape (B, d)

    Returns
    -------
    scalar tensor (0 with a graph when ``B < 2`` or ``d < 2``)
    """
    n, d = latents.shape
    if n < 2 or d < 2:
        return latents.sum() * 0.0
    x = latents - latents.mean(dim=0, keepdim=True)
    x = x / torch.sqrt(x.pow(2).mean(dim=0, keepdim=True) + 1e-4)
    corr = (x.T @ x) / n
    off = corr - torch.diag(torch.diagonal(corr))
    return off.pow(2).sum() / (d * (d - 1))


def coordinate_loss(
    logits: torch.Tensor, y: torch.Tensor, grid_shape: tuple[int, int]
) -> torch.Tensor:
    """Grid coordinate regression ``L_coord`` (method §6).

    With ``p = softmax(logits)`` over the ``N * M`` cells, ``row_hat = sum_i
    p_i (i // M)`` and ``col_hat = sum_i p_i (i % M)``; the loss is
    ``SmoothL1(row_hat, y // M) + SmoothL1(col_hat, y % M)``, each averaged
    over the batch (``beta = 1``).

    Parameters
    ----------
    logits : tensor of shape (B, N * M)
        Class logits, one per grid cell (cell ``i`` is row ``i // M``,
        column ``i % M``).
    y : integer tensor of shape (B,)
        True cells in ``0 .. N*M - 1``.
    grid_shape : (int, int)
        ``(N, M)``: rows and columns of the grid.

    Returns
    -------
    scalar tensor
    """
    n_rows, n_cols = (int(v) for v in grid_shape)
    n_cells = n_rows * n_cols
    if logits.ndim != 2 or logits.shape[1] != n_cells:
        raise ValueError(
            f"logits must have shape (B, {n_cells}) for a {n_rows} x {n_cols} grid, "
            f"got {tuple(logits.shape)}."
        )
    if y.shape != (logits.shape[0],):
        raise ValueError(f"y must have shape ({logits.shape[0]},), got {tuple(y.shape)}.")
    y = y.long()
    if y.numel() and (int(y.min()) < 0 or int(y.max()) >= n_cells):
        raise ValueError(f"y must hold cells in 0..{n_cells - 1}.")
    p = torch.softmax(logits, dim=1)
    cells = torch.arange(n_cells, device=logits.device)
    row_hat = p @ (cells // n_cols).to(p.dtype)
    col_hat = p @ (cells % n_cols).to(p.dtype)
    return F.smooth_l1_loss(row_hat, (y // n_cols).to(p.dtype)) + F.smooth_l1_loss(
        col_hat, (y % n_cols).to(p.dtype)
    )


def keep_loss(
    s_hat: torch.Tensor,
    s_target: torch.Tensor,
    *,
    mask: torch.Tensor | None = None,
    lambda_latent: float = 1.0,
    lambda_cos: float = 0.1,
) -> torch.Tensor:
    """Stage 2 keep term ``L_keep = 1.0 * MSE + 0.1 * (1 - cos)`` on masked rows (method §6).

    Parameters
    ----------
    s_hat : tensor of shape (B, d)
        Stage 1 predictions during fine-tuning.
    s_target : tensor of shape (B, d)
        EMA-target latents of the next window; detached here. Rows outside
        ``mask`` may hold anything (even NaN): they are never used.
    mask : bool tensor of shape (B,), optional
        Rows that have a next window in the same event; all rows by default.
    lambda_latent, lambda_cos : float, default=1.0 and 0.1
        Weights of the two terms.

    Returns
    -------
    scalar tensor
        The loss averaged over the masked rows (same as
        :func:`latent_prediction_loss` on them); a zero that still carries
        a graph to ``s_hat`` when no row is masked.
    """
    _check_pair(s_hat, s_target)
    if mask is None:
        mask = torch.ones(s_hat.shape[0], dtype=torch.bool, device=s_hat.device)
    if mask.shape != (s_hat.shape[0],):
        raise ValueError(f"mask must have shape ({s_hat.shape[0]},), got {tuple(mask.shape)}.")
    mask = mask.to(torch.bool)
    # unmasked target rows are replaced by the prediction itself, so they add exactly
    # zero and a NaN there cannot leak into the gradient (NaN * 0 is NaN)
    target = torch.where(mask[:, None], s_target.detach(), s_hat.detach())
    mse = ((s_hat - target) ** 2).mean(dim=1)
    cos = 1.0 - F.cosine_similarity(s_hat, target, dim=-1, eps=_COS_EPS)
    per_row = (lambda_latent * mse + lambda_cos * cos) * mask.to(s_hat.dtype)
    # branch-free mean over masked rows: no host sync, and 0 (with a graph) if none
    return per_row.sum() / mask.sum().clamp_min(1).to(s_hat.dtype)
