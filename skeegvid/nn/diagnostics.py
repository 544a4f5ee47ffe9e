"""Latent diagnostics of Stage 1: scale-free error, spread and collapse.

The raw latent MSE is not comparable across epochs: the EMA target's variance
grows during training, so the MSE can rise while predictions improve, and it
can fall while the latents collapse toward a constant. These statistics are
computed per batch, detached, from what the Stage 1 forward pass already
returns, and logged per epoch in the estimator's ``history_``.
"""

from __future__ import annotations

import torch

__all__ = ["latent_diagnostics", "participation_ratio"]


def participation_ratio(latents: torch.Tensor) -> torch.Tensor:
    """Effective dimensionality ``(sum λ)^2 / sum λ^2`` of the latents' covariance.

    Parameters
    ----------
    latents : tensor of shape (B, d)

    Returns
    -------
    scalar tensor
        Between 1 (every latent on one line: collapse) and ``min(B - 1, d)``;
        0 when the batch has no spread at all.
    """
    x = latents.detach().float()
    if x.shape[0] < 2:
        return x.new_zeros(())
    x = x - x.mean(0, keepdim=True)
    # The Gram matrix has the same non-zero eigenvalues as the covariance.
    small = x @ x.T if x.shape[0] <= x.shape[1] else x.T @ x
    eig = torch.linalg.eigvalsh(small / (x.shape[0] - 1)).clamp_min(0)
    total = eig.sum()
    if total <= 0:
        return x.new_zeros(())
    return total**2 / (eig**2).sum()


def latent_diagnostics(
    s_hat: torch.Tensor, s_target: torch.Tensor, s_online: torch.Tensor
) -> dict[str, torch.Tensor]:
    """Scale-free latent error and the spread of the online and target latents.

    Parameters
    ----------
    s_hat : tensor of shape (B, d)
        Predicted next latents.
    s_target : tensor of shape (B, d)
        EMA-target latents of the next windows.
    s_online : tensor of shape (B, d)
        Online-encoder latents of the current windows.

    Returns
    -------
    dict of detached scalar tensors
        ``latent_nmse`` (MSE divided by the target's variance: 1 is what
        predicting the target's mean achieves, whatever its scale),
        ``online_var`` / ``target_var`` (mean per-dimension variance over the
        batch) and ``online_pr`` / ``target_pr`` (participation ratios).
    """
    s_hat, s_target, s_online = (t.detach().float() for t in (s_hat, s_target, s_online))
    target_var = (
        s_target.var(0, unbiased=False).mean() if len(s_target) > 1 else s_target.new_zeros(())
    )
    mse = (s_hat - s_target).pow(2).mean()
    nmse = mse / target_var if target_var > 0 else torch.full_like(mse, float("nan"))
    online_var = (
        s_online.var(0, unbiased=False).mean() if len(s_online) > 1 else s_online.new_zeros(())
    )
    return {
        "latent_nmse": nmse,
        "online_var": online_var,
        "target_var": target_var,
        "online_pr": participation_ratio(s_online),
        "target_pr": participation_ratio(s_target),
    }
