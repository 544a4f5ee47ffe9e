"""Any braindecode model as a Stage 1 backbone (method §7, the "TLP-" variants).

* :func:`build_backbone` turns a name, a class or an instance (looked up by
  :func:`~skeegvid.nn.registry.resolve_backbone_class`) into a model sized for
  the data, with errors that say which model and which input shape did not fit.
* :func:`attach_latent_adapter` replaces the model's classifier head
  (``final_layer``) by a :class:`LatentAdapter` so that ``backbone(x)`` returns
  the latent ``z_t`` of shape ``(batch, latent_dim)``.
* Stage 2 puts the pretrained body back under a fresh ORIGINAL head with
  :func:`skeegvid.nn.tlp.load_matching_state`.

braindecode is imported lazily, inside the functions that need it.
"""

from __future__ import annotations

import copy
import inspect
import math
import warnings
from typing import Any

import torch
from torch import nn

from .._runtime import known_warnings_hidden
from .registry import BACKBONE_ALIASES, resolve_backbone_class

__all__ = [
    "BACKBONE_ALIASES",
    "DEEP4_LENGTH_PARAMS",
    "LatentAdapter",
    "adapt_deep4_lengths",
    "attach_latent_adapter",
    "build_backbone",
    "resolve_backbone_class",
]

#: Signal-related constructor arguments filled in from the data.
_SIGNAL_ARGS = ("n_chans", "n_outputs", "n_times", "sfreq", "chs_info", "input_window_seconds")

#: Deep4Net's temporal length parameters (adapted by :func:`adapt_deep4_lengths`).
DEEP4_LENGTH_PARAMS = (
    "filter_time_length",
    "filter_length_2",
    "filter_length_3",
    "filter_length_4",
    "pool_time_length",
    "pool_time_stride",
)

# Words that mark a constructor argument as a temporal length (for error advice).
_LENGTH_WORDS = ("length", "kernel", "pool", "stride", "window", "dilation", "patch", "depth")


def _deep4_min_n_times(filter_lengths: tuple[int, int, int, int], pool: int, stride: int) -> int:
    """Fewest input samples for which Deep4Net (``stride_before_pool=False``) runs.

    Works back from one output sample through the four conv+pool blocks, as
    braindecode's ``Deep4Net._get_min_n_times`` does.
    """
    min_len = 1
    for f in reversed(filter_lengths):
        min_len = stride * (min_len - 1) + pool  # undo the pooling
        min_len += f - 1  # undo the 'valid' convolution
    return min_len


def adapt_deep4_lengths(n_times: int) -> dict[str, int]:
    """Deep4Net length parameters that fit ``n_times`` samples (empty if defaults fit).

    braindecode's defaults (filters of 10 samples, max-pooling 3 with stride 3,
    four blocks) need 441 samples; its own fallback rescales every length by
    ``n_times / 441`` and truncates, which turns the pooling into 1 (no
    down-sampling at all) for 1-s windows. This rule instead keeps the four
    blocks and changes as little as possible, first keeping the temporal filter
    lengths (they set the frequency selectivity):

    1. filters 10, pool 3 / stride 3 (the defaults) if they fit (>= 441);
    2. else filters 10, pool 2 / stride 2 (fits >= 151: 250 and 256 samples);
    3. else pool 2 / stride 2 and the longest common filter length from 9 down
       to 3 that fits (128 samples -> 8; fits >= 46 samples);
    4. else nothing (braindecode's own fallback, then the dry run, decide).

    Parameters
    ----------
    n_times : int
        Samples per input window.

    Returns
    -------
    params : dict of str to int
        Values for :data:`DEEP4_LENGTH_PARAMS`, or ``{}`` when nothing changes.
    """
    if _deep4_min_n_times((10, 10, 10, 10), 3, 3) <= n_times:
        return {}
    for pool, filt in [(2, 10), *[(2, f) for f in range(9, 2, -1)]]:
        if _deep4_min_n_times((filt,) * 4, pool, pool) <= n_times:
            return {
                "filter_time_length": filt,
                "filter_length_2": filt,
                "filter_length_3": filt,
                "filter_length_4": filt,
                "pool_time_length": pool,
                "pool_time_stride": pool,
            }
    return {}


def _is_deep4(cls: type) -> bool:
    try:
        from braindecode.models import Deep4Net
    except ImportError:  # pragma: no cover - braindecode is a dependency
        return False
    return issubclass(cls, Deep4Net)


def _length_params(cls: type) -> list[str]:
    """Constructor arguments of ``cls`` that look like temporal lengths."""
    try:
        params = inspect.signature(cls).parameters
    except (TypeError, ValueError):
        return []
    return [
        p
        for p in params
        if p not in _SIGNAL_ARGS and any(word in p.lower() for word in _LENGTH_WORDS)
    ]


def _deepcopy(module: nn.Module) -> nn.Module:
    try:
        return copy.deepcopy(module)
    except RuntimeError as err:
        raise ValueError(
            f"Backbone {type(module).__name__} cannot be deep-copied ({err}); skeegvid needs "
            "copies (the user's model is never modified, and Stage 1 keeps an EMA target)."
        ) from err


def _shape_error(name: str, cls: type | None, shape: str, err: Exception) -> ValueError:
    text = str(err).rstrip(". ")
    if "sfreq" in text:
        advice = "This model needs the sampling rate: pass sfreq=."
    elif "chs_info" in text:
        advice = "This model needs channel information: pass chs_info= (MNE info['chs'])."
    else:
        params = _length_params(cls) if cls is not None else []
        where = f" (its candidates: {', '.join(params)})" if params else ""
        advice = (
            "Use longer windows, or pass smaller temporal sizes (kernels, pooling, windows) "
            f"in module_kwargs{where}."
        )
    return ValueError(
        f"Backbone {name} does not run on input {shape}: {type(err).__name__}: {text}. {advice}"
    )


def _dry_run(model: nn.Module, n_chans: int, n_times: int, batch_size: int = 2) -> Any:
    """Forward a fixed random batch in eval mode without gradients; restore modes.

    A private generator keeps the global torch RNG untouched.
    """
    param = next(iter(model.parameters()), None)
    device = param.device if param is not None else torch.device("cpu")
    dtype = param.dtype if param is not None and param.is_floating_point() else torch.float32
    gen = torch.Generator().manual_seed(0)
    x = torch.randn(batch_size, n_chans, n_times, generator=gen).to(device=device, dtype=dtype)
    modes = [(m, m.training) for m in model.modules()]
    model.eval()
    try:
        with torch.no_grad():
            return model(x)
    finally:
        for m, mode in modes:
            m.training = mode


def _signal_kwargs(
    cls: type, n_chans: int, n_outputs: int, n_times: int, sfreq: float | None, chs_info
) -> dict[str, Any]:
    params = inspect.signature(cls).parameters
    values = {
        "n_chans": n_chans,
        "n_outputs": n_outputs,
        "n_times": n_times,
        "sfreq": sfreq,
        "chs_info": chs_info,
        "input_window_seconds": None if sfreq is None else n_times / float(sfreq),
    }
    return {k: v for k, v in values.items() if k in params and v is not None}


def _check_instance(module: nn.Module, expected: dict[str, int]) -> None:
    mismatched = []
    for attr, value in expected.items():
        try:
            have = getattr(module, attr)
        except (AttributeError, ValueError):  # braindecode properties raise when unset
            continue
        if have is not None and int(have) != int(value):
            mismatched.append(f"{attr}={have} (data: {value})")
    if mismatched:
        raise ValueError(
            f"The {type(module).__name__} instance does not match the data: "
            f"{', '.join(mismatched)}. Build it for this data, or pass its class or name "
            "so it is sized automatically."
        )


def build_backbone(
    module: str | type | nn.Module,
    *,
    n_chans: int,
    n_outputs: int,
    n_times: int,
    sfreq: float | None = None,
    chs_info: list[dict] | None = None,
    module_kwargs: dict[str, Any] | None = None,
) -> nn.Module:
    """Build a backbone for windows of ``(n_chans, n_times)`` and ``n_outputs`` classes.

    Parameters
    ----------
    module : str, type or nn.Module
        A name (see :func:`resolve_backbone_class`), a model class, or an
        instance. A class is instantiated with the signal arguments its
        signature accepts (``n_chans``, ``n_outputs``, ``n_times``, ``sfreq``,
        ``chs_info``, ``input_window_seconds``) plus ``module_kwargs``. An
        instance is deep-copied (the user's object is never modified) after
        checking that its ``n_chans`` / ``n_times`` / ``n_outputs`` agree with
        the data.
    n_chans, n_outputs, n_times : int
        Channels, classes and samples per window.
    sfreq : float or None
        Sampling rate in Hz (needed by e.g. FBCNet, IFNet, TSception).
    chs_info : list of dict or None
        MNE channel information (``info["chs"]``), for models that need it.
    module_kwargs : dict or None
        Further constructor arguments (classes and names only).

    Returns
    -------
    model : nn.Module
        The backbone; it has been run once on a dummy batch of this shape.

    Raises
    ------
    ValueError
        If the model cannot be built or does not run on this input shape (the
        message names the model, the shape, the original error and the
        parameters to change), or if an instance does not match the data.

    Warns
    -----
    UserWarning
        Once, when Deep4Net's length parameters are shortened to fit
        ``n_times`` (see :func:`adapt_deep4_lengths`); not when
        ``module_kwargs`` sets any of them.
    """
    n_chans, n_outputs, n_times = int(n_chans), int(n_outputs), int(n_times)
    shape = f"(n_chans={n_chans}, n_times={n_times}, sfreq={sfreq})"
    module_kwargs = dict(module_kwargs or {})

    if isinstance(module, nn.Module):
        if module_kwargs:
            raise ValueError(
                "module_kwargs cannot be applied to a backbone instance; pass its class or "
                "name instead, or configure the instance before passing it."
            )
        _check_instance(module, {"n_chans": n_chans, "n_times": n_times, "n_outputs": n_outputs})
        model = _deepcopy(module)
        name, cls = type(module).__name__, type(module)
    else:
        cls = resolve_backbone_class(module)
        name = cls.__name__
        kwargs = _signal_kwargs(cls, n_chans, n_outputs, n_times, sfreq, chs_info)
        clash = sorted(k for k in module_kwargs if k in kwargs)
        if clash:
            raise ValueError(
                f"module_kwargs sets {', '.join(clash)}, which are taken from the data; "
                "remove them."
            )
        if _is_deep4(cls) and not any(
            p in module_kwargs for p in (*DEEP4_LENGTH_PARAMS, "stride_before_pool")
        ):
            adapted = adapt_deep4_lengths(n_times)
            if adapted:
                warnings.warn(
                    f"Deep4Net's default lengths need 441 samples, the windows have {n_times}: "
                    f"using {adapted} (4 blocks kept). Set any of these in module_kwargs "
                    "to choose them yourself.",
                    UserWarning,
                    stacklevel=2,
                )
                module_kwargs.update(adapted)
        try:
            with known_warnings_hidden():  # e.g. braindecode's EEGNet on its own default
                model = cls(**kwargs, **module_kwargs)
        except Exception as err:
            raise _shape_error(name, cls, shape, err) from err

    try:
        out = _dry_run(model, n_chans, n_times)
    except Exception as err:
        raise _shape_error(name, cls, shape, err) from err
    if not (torch.is_tensor(out) and tuple(out.shape) == (2, n_outputs)):
        got = tuple(out.shape) if torch.is_tensor(out) else type(out).__name__
        raise ValueError(
            f"Backbone {name} returns {got} on input {shape}, not (batch, n_outputs) = "
            f"(2, {n_outputs}); only classifiers with one output per window can be backbones."
        )
    return model


class LatentAdapter(nn.Module):
    """Latent adaptation layer replacing a classifier head: flatten, then Linear.

    Parameters
    ----------
    in_features : int
        Size of the flattened features the head received.
    latent_dim : int
        Size of the latent ``z_t``.
    """

    def __init__(self, in_features: int, latent_dim: int):
        super().__init__()
        self.in_features = int(in_features)
        self.latent_dim = int(latent_dim)
        self.linear = nn.Linear(self.in_features, self.latent_dim)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.linear(x.flatten(1))

    def extra_repr(self) -> str:
        return f"in_features={self.in_features}, latent_dim={self.latent_dim}"


class _ShapeProbe(nn.Identity):
    """Identity that records the shape of what it receives (for the dry run)."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        self.seen_shape = tuple(x.shape)
        return x


def attach_latent_adapter(
    backbone: nn.Module, latent_dim: int, *, n_chans: int, n_times: int
) -> tuple[nn.Module, nn.Module]:
    """Replace the classifier head so that ``backbone(x)`` returns ``(batch, latent_dim)``.

    The whole ``final_layer`` (whatever it holds: a Linear, a Sequential with
    a convolutional classifier, a squeeze or a (log-)softmax) is replaced, so
    no softmax is ever applied to the latent. The size of the features the head
    received is found by a dry run (eval mode, no gradients, train/eval modes
    restored afterwards) with the head replaced by a shape probe.

    * A single head becomes a :class:`LatentAdapter` (flatten + Linear), so
      non-flat feature maps (EEGNet ``(B,16,1,T')``, Deep4Net ``(B,200,T',1)``,
      TCFormer ``(B,64,1)``, ...) are handled.
    * A ``ModuleList`` of heads (ATCNet: one head per sliding window, whose
      outputs the model averages) becomes a ``ModuleList`` of adapters, one per
      slot, sized from what each slot receives; the model then returns the
      mean of the per-window latents, exactly as it averaged per-window logits.
    * Models with ``provides_latent = True`` (:class:`~skeegvid.nn.encoder.EEGVIDEncoder`)
      get an ``Identity`` head when ``latent_dim`` equals their own
      ``latent_dim`` (``z_t = S_t``), else a :class:`LatentAdapter` on ``S_t``.

    Parameters
    ----------
    backbone : nn.Module
        A model with a ``final_layer`` attribute used by its ``forward``. It is
        deep-copied, never modified.
    latent_dim : int
        Size of the latent.
    n_chans, n_times : int
        Input shape for the dry run.

    Returns
    -------
    adapted : nn.Module
        A copy of ``backbone`` with the latent adapter as ``final_layer``.
    original_head : nn.Module
        The original ``final_layer`` (a copy).

    Raises
    ------
    ValueError
        If the model has no ``final_layer``, its forward does not go through
        it, or the adapted model does not return ``(batch, latent_dim)``.
    """
    name = type(backbone).__name__
    latent_dim = int(latent_dim)
    if not isinstance(getattr(backbone, "final_layer", None), nn.Module):
        raise ValueError(
            f"Backbone {name} has no `final_layer` module to replace by a latent adapter; "
            "braindecode models all have one, custom models must name their head so."
        )
    adapted = _deepcopy(backbone)
    original_head = adapted.final_layer

    if getattr(adapted, "provides_latent", False) and hasattr(adapted, "latent_dim"):
        own = int(adapted.latent_dim)
        adapted.final_layer = nn.Identity() if own == latent_dim else LatentAdapter(own, latent_dim)
    else:
        slots = len(original_head) if isinstance(original_head, nn.ModuleList) else None
        probes = [_ShapeProbe() for _ in range(slots or 1)]
        adapted.final_layer = nn.ModuleList(probes) if slots is not None else probes[0]
        try:
            _dry_run(adapted, n_chans, n_times)
        except Exception as err:
            raise ValueError(
                f"Backbone {name} does not run with its head replaced (input n_chans={n_chans}, "
                f"n_times={n_times}): {type(err).__name__}: {err}."
            ) from err
        missing = [i for i, p in enumerate(probes) if not hasattr(p, "seen_shape")]
        if missing:
            raise ValueError(
                f"Backbone {name}'s forward does not pass through final_layer"
                f"{'' if slots is None else f' slots {missing}'}, so its head cannot be "
                "replaced by a latent adapter."
            )
        adapters = [LatentAdapter(math.prod(p.seen_shape[1:]), latent_dim) for p in probes]
        adapted.final_layer = nn.ModuleList(adapters) if slots is not None else adapters[0]

    try:
        out = _dry_run(adapted, n_chans, n_times)
    except Exception as err:  # pragma: no cover - the probe run already passed
        raise ValueError(f"Backbone {name} fails with its latent adapter: {err}") from err
    if not (torch.is_tensor(out) and tuple(out.shape) == (2, latent_dim)):
        got = tuple(out.shape) if torch.is_tensor(out) else type(out).__name__
        raise ValueError(
            f"Backbone {name} with a latent adapter returns {got}, not (batch, latent_dim) = "
            f"(2, {latent_dim}); its forward transforms the head's output further."
        )
    return adapted, original_head
