"""Loss terms of Stage 1 and Stage 2 (SPEC §5, §6).

Conventions *(ours, where the study writes ``||.||^2``)*: the squared error
is ``F.mse_loss`` with ``reduction="mean"``, i.e. the mean over the batch of
the mean squared error over the ``d`` latent dimensions (a per-dimension
scale, so the weights do not depend on ``d``). The cosine term is the batch
mean of ``1 - cos``. Targets are detached inside (stop-gradient).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

__all__ = ["coordinate_loss", "keep_loss", "latent_prediction_loss"]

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


def coordinate_loss(
    logits: torch.Tensor, y: torch.Tensor, grid_shape: tuple[int, int]
) -> torch.Tensor:
    """Grid coordinate regression ``L_coord`` (SPEC §6).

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
    """Stage 2 keep term ``L_keep = 1.0 * MSE + 0.1 * (1 - cos)`` on masked rows (SPEC §6).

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
