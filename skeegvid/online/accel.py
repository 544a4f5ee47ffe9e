"""A faster inference copy of a fitted network, for one window at a time.

Batch-1 inference on a CPU is dominated by per-operation overhead, not by
arithmetic. Exact rewrites of a deep copy (the estimator's own network
is never touched) remove most of it:

1. **Dilated 1-D convolutions** become undilated ones with zeros between the
   kernel taps. PyTorch runs a dilated convolution on a batch of one through
   a slow generic path (``slow_conv_dilated2d``, hundreds of small copies per
   call); the zero-filled kernel gives the same sums.
2. **Conv1d + BatchNorm1d** pairs inside ``nn.Sequential`` are folded into one
   convolution (eval-mode statistics).
3. **EEG-VID fusions** (:mod:`.fused`): its four parallel temporal
   convolutions become one (with the BatchNorm after them folded in), and the
   constants that its predictor and intent branch rebuilt on every call (the
   rotary tables, the attention mask) are computed once.
4. **TorchScript**: the per-window step is traced (:func:`torch.jit.trace`),
   frozen and optimised for inference, which removes the Python dispatch of
   every operation.

Each result is checked against the eager network on a probe input and
dropped, with a warning, when it differs by more than a tolerance or when
tracing fails, so the decoder always runs the network the estimator holds.
"""

from __future__ import annotations

import copy
import warnings

import torch
from torch import nn

__all__ = ["AccelerationWarning", "inference_copy", "trace_step"]

#: Largest absolute difference accepted between an accelerated and the eager output.
TOLERANCE = 1e-4


class AccelerationWarning(UserWarning):
    """An accelerated network could not be used; the eager one runs instead."""


def inference_copy(module: nn.Module, *, rewrite: bool = True, fuse: bool = True) -> nn.Module:
    """A deep copy in eval mode, without gradients, with the exact rewrites applied.

    Parameters
    ----------
    module : nn.Module
    rewrite : bool, default=True
        Undilate dilated ``Conv1d`` and fold ``Conv1d`` + ``BatchNorm1d``.
    fuse : bool, default=True
        With ``rewrite``, also the EEG-VID rewrites of :mod:`.fused` (one
        temporal convolution, precomputed rotary tables and attention mask).

    Returns
    -------
    nn.Module
    """
    out = copy.deepcopy(module).eval().requires_grad_(False)
    if rewrite:
        if fuse:
            from .fused import fuse_eegvid

            fuse_eegvid(out)
        _rewrite(out)
    return out


def _rewrite(module: nn.Module) -> None:
    from torch.nn.utils.fusion import fuse_conv_bn_eval

    for name, child in list(module.named_children()):
        if isinstance(child, nn.Sequential):
            items = list(child)
            for i in range(len(items) - 1):
                conv, bn = items[i], items[i + 1]
                if (
                    type(conv) is nn.Conv1d
                    and type(bn) is nn.BatchNorm1d
                    and bn.track_running_stats
                    and bn.running_mean is not None
                ):
                    child[i] = fuse_conv_bn_eval(conv, bn).requires_grad_(False)
                    child[i + 1] = nn.Identity()
                    items = list(child)
        if _undilatable(child):
            setattr(module, name, _undilate(child))
        else:
            _rewrite(child)


def _undilatable(conv: nn.Module) -> bool:
    return (
        type(conv) is nn.Conv1d
        and conv.dilation[0] > 1
        and conv.padding_mode == "zeros"
        and not isinstance(conv.padding, str)
    )


def _undilate(conv: nn.Conv1d) -> nn.Conv1d:
    d, k = conv.dilation[0], conv.kernel_size[0]
    new = nn.Conv1d(
        conv.in_channels,
        conv.out_channels,
        (k - 1) * d + 1,
        stride=conv.stride,
        padding=conv.padding,
        groups=conv.groups,
        bias=conv.bias is not None,
    )
    with torch.no_grad():
        new.weight.zero_()
        new.weight[:, :, ::d] = conv.weight
        if conv.bias is not None:
            new.bias.copy_(conv.bias)
    return new.to(conv.weight.device, conv.weight.dtype).requires_grad_(False)


def _fill_braindecode_properties(module: nn.Module) -> None:
    """Tracing reads every attribute; braindecode raises on an unset ``chs_info``."""
    for sub in module.modules():
        if hasattr(type(sub), "chs_info") and getattr(sub, "_chs_info", 0) is None:
            n_chans = getattr(sub, "_n_chans", None) or 0
            sub._chs_info = [{"ch_name": str(i)} for i in range(int(n_chans))]


def trace_step(step: nn.Module, example: tuple[torch.Tensor, ...]):
    """Trace, freeze and optimise ``step``; fall back to ``step`` itself.

    Parameters
    ----------
    step : nn.Module
        In eval mode, without gradients; ``step(*example)`` returns a tensor
        or a tuple of tensors.
    example : tuple of tensors
        Inputs of the shapes that will be used.

    Returns
    -------
    callable
        The frozen, optimised TorchScript module; else a traced function
        (when the module cannot be scripted as a whole); else ``step``
        itself, with an :class:`AccelerationWarning` that says why. A trace
        whose outputs differ from the eager ones by more than
        :data:`TOLERANCE` is not used.
    """
    errors = []
    for how in ("module", "function"):
        try:
            fast = _trace(step, example, how)
            probe = tuple(torch.randn_like(t) if t.is_floating_point() else t for t in example)
            with torch.inference_mode():
                diff = max(
                    _max_difference(step(*probe), fast(*probe)),
                    _max_difference(step(*example), fast(*example)),
                )
        except Exception as err:  # tracing is best effort: never block decoding
            errors.append(f"{how}: {type(err).__name__}: {str(err)[:200]}")
            continue
        if diff <= TOLERANCE:
            return fast
        errors.append(f"{how}: differs from the eager network by {diff:.2g} > {TOLERANCE:g}")
    warnings.warn(
        "Could not trace the network for fast inference (" + "; ".join(errors) + "); "
        "decoding runs it eagerly (slower, same results).",
        AccelerationWarning,
        stacklevel=3,
    )
    return step


def _trace(step: nn.Module, example: tuple[torch.Tensor, ...], how: str):
    # nn.statistics builds the spectral-bin matrix from int() sizes, so the traced
    # window length becomes a constant of the trace, as it is of the window length.
    with torch.no_grad(), warnings.catch_warnings():
        warnings.simplefilter("ignore")  # TracerWarnings about constants
        if how == "module":
            _fill_braindecode_properties(step)
            traced = torch.jit.trace(step, example, check_trace=False)
            return torch.jit.optimize_for_inference(torch.jit.freeze(traced.eval()))

        def function(*inputs):
            return step(*inputs)

        return torch.jit.trace(function, example, check_trace=False)


def _max_difference(a, b) -> float:
    a = a if isinstance(a, tuple | list) else (a,)
    b = b if isinstance(b, tuple | list) else (b,)
    return max(float((x - y).abs().max()) for x, y in zip(a, b))
