"""The exponential-moving-average target network (method §5, §7).

The Stage 1 target ``S_{t+1} = E_bar(x_{t+1})`` comes from an EMA copy of
the encoder (or backbone), ``theta_bar <- decay * theta_bar + (1 - decay) *
theta`` with ``decay = 0.995``, and is never trained by gradients.
"""

from __future__ import annotations

import copy

import torch
from torch import nn

__all__ = ["ema_update", "make_ema_copy"]


def make_ema_copy(module: nn.Module) -> nn.Module:
    """Deep-copy ``module`` as a frozen EMA target.

    Parameters
    ----------
    module : nn.Module
        The online network.

    Returns
    -------
    nn.Module
        An independent copy with ``requires_grad=False`` on every parameter.
        Its train/eval flag is copied from ``module`` and is not forced:
        the owner decides (``.train()``/``.eval()`` on a parent propagates
        as usual). Works with torch parametrizations (braindecode's max-norm
        EEGNet), which deep-copy but do not pickle.
    """
    target = copy.deepcopy(module)
    for param in target.parameters():
        param.requires_grad_(False)
    return target


@torch.no_grad()
def ema_update(target: nn.Module, online: nn.Module, decay: float = 0.995) -> nn.Module:
    """Move ``target`` towards ``online`` in place: ``t <- decay * t + (1 - decay) * o``.

    Parameters are matched by name (``named_parameters``), so the raw
    ``parametrizations.<name>.original`` tensors of parametrized modules are
    averaged and the parametrization is applied to the average. Buffers
    (BatchNorm running statistics, ``num_batches_tracked``) are COPIED from
    ``online``, not averaged *(ours)*: they are statistics of the data, not
    weights, and the online encoder's are the current ones.

    Parameters
    ----------
    target : nn.Module
        EMA copy made by :func:`make_ema_copy`; updated in place.
    online : nn.Module
        The trained network, same architecture.
    decay : float, default=0.995
        EMA coefficient in [0, 1]; 1 freezes the target, 0 copies online.

    Returns
    -------
    nn.Module
        ``target``.
    """
    if not 0.0 <= decay <= 1.0:
        raise ValueError(f"decay must be in [0, 1], got {decay}.")
    online_params = dict(online.named_parameters())
    target_params = dict(target.named_parameters())
    if online_params.keys() != target_params.keys():
        raise ValueError("target and online modules have different parameters.")
    for name, t_param in target_params.items():
        t_param.mul_(decay).add_(online_params[name].detach(), alpha=1.0 - decay)
    online_buffers = dict(online.named_buffers())
    for name, t_buf in target.named_buffers():
        if name not in online_buffers:
            raise ValueError(f"online module has no buffer {name!r}.")
        t_buf.copy_(online_buffers[name])
    return target
