"""Tests for the backbone adapter (SPEC §7): names, building, latent heads, restoring."""

from __future__ import annotations

import warnings

import pytest
import torch
from torch import nn

from skeegvid.nn.backbone import (
    BACKBONE_ALIASES,
    LatentAdapter,
    adapt_deep4_lengths,
    attach_latent_adapter,
    build_backbone,
    resolve_backbone_class,
)
from skeegvid.nn.encoder import EEGVIDEncoder
from skeegvid.nn.tlp import load_matching_state

SHAPES = {
    "22x250": (22, 250, 250.0),
    "3x250": (3, 250, 250.0),
    "4x256": (4, 256, 256.0),
}
# braindecode 1.8.1 motor-imagery models (plus ours) expected to work on every shape.
MODELS = [
    "EEGNet",
    "ShallowFBCSPNet",
    "Deep4Net",
    "EEGConformer",
    "ATCNet",
    "EEGITNet",
    "EEGNeX",
    "EEGTCNet",
    "EEGInceptionMI",
    "TIDNet",
    "SCCNet",
    "FBCNet",
    "IFNet",
    "TSception",
    "CTNet",
    "MSVTNet",
    "EEGSimpleConv",
    "ContraWR",
    "TCFormer",
    "FBLightConvNet",
    "FBMSNet",
    "SincShallowNet",
    "AttentionBaseNet",
    "eegvid",
]
# (model, shape) pairs that genuinely cannot run: the error must be clear.
EXPECTED_ERRORS = [
    ("HybridNet", (22, 250, 250.0)),  # a 421-sample kernel after pooling
    ("HybridNet", (3, 250, 250.0)),
    ("HybridNet", (4, 256, 256.0)),
    ("FBLightConvNet", (3, 128, 128.0)),  # its win_len is 250 samples
]
N_OUTPUTS, LATENT = 3, 8
# Every model runs on 3x250 by default; the other shapes only for the headline
# backbones, the rest is marked slow (the whole grid takes minutes on 2 busy cores).
_HEADLINE = {"EEGNet", "ShallowFBCSPNet", "Deep4Net", "EEGConformer", "eegvid"}


def _cases():
    for shape_id, shape in SHAPES.items():
        for name in MODELS:
            slow = shape_id != "3x250" and name not in _HEADLINE
            marks = [pytest.mark.slow] if slow else []
            yield pytest.param(name, shape, id=f"{name}-{shape_id}", marks=marks)


def _x(n_chans, n_times, seed=0):
    return torch.randn(2, n_chans, n_times, generator=torch.Generator().manual_seed(seed))


def _body_params(model):
    return {k: p for k, p in model.named_parameters() if not k.startswith("final_layer")}


@pytest.mark.parametrize(("name", "shape"), list(_cases()))
def test_smoke_braindecode_models(name, shape):
    n_chans, n_times, sfreq = shape
    torch.manual_seed(0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = build_backbone(
            name, n_chans=n_chans, n_outputs=N_OUTPUTS, n_times=n_times, sfreq=sfreq
        )
    head_type = type(model.final_layer)
    adapted, head = attach_latent_adapter(model, LATENT, n_chans=n_chans, n_times=n_times)
    assert type(head) is head_type
    assert type(model.final_layer) is head_type  # the input model is untouched
    x = _x(n_chans, n_times)

    # Stage 2's path: an untrained adapted body under a fresh original head gives back
    # the original model.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        restored = build_backbone(
            name, n_chans=n_chans, n_outputs=N_OUTPUTS, n_times=n_times, sfreq=sfreq
        )
    restored.final_layer.load_state_dict(model.final_layer.state_dict())
    load_matching_state(restored, adapted.state_dict())
    # (parametrized heads get a new class per instance: compare names)
    assert type(restored.final_layer).__name__ == head_type.__name__
    model.eval()
    restored.eval()
    with torch.no_grad():
        y = restored(x)
        assert y.shape == (2, N_OUTPUTS)
        torch.testing.assert_close(y, model(x))

    # The latent: right shape, finite, gradients reach the body.
    adapted.train()
    z = adapted(x)
    assert z.shape == (2, LATENT)
    assert torch.isfinite(z).all()
    z.pow(2).sum().backward()
    grads = [p.grad for p in _body_params(adapted).values() if p.requires_grad]
    assert any(g is not None and g.abs().sum() > 0 for g in grads)


@pytest.mark.parametrize(("name", "shape"), EXPECTED_ERRORS)
def test_models_that_cannot_take_a_shape_fail_clearly(name, shape):
    n_chans, n_times, sfreq = shape
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(ValueError) as info:
            build_backbone(name, n_chans=n_chans, n_outputs=2, n_times=n_times, sfreq=sfreq)
    msg = str(info.value)
    assert name in msg and f"n_times={n_times}" in msg and "module_kwargs" in msg


def test_model_needing_sfreq_says_so():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(ValueError, match=r"FBCNet.*pass sfreq="):
            build_backbone("FBCNet", n_chans=3, n_outputs=2, n_times=250)


# ---------------------------------------------------------------- names


def test_aliases():
    from braindecode.models import Deep4Net, EEGConformer, EEGNet, ShallowFBCSPNet, TIDNet

    assert BACKBONE_ALIASES["eegnetv4"] == "EEGNet"
    assert resolve_backbone_class("EEGNetv4") is EEGNet
    assert resolve_backbone_class("eegnet") is EEGNet
    for alias in ("deep4", "DeepConvNet", "deep4net"):
        assert resolve_backbone_class(alias) is Deep4Net
    assert resolve_backbone_class("Shallow") is ShallowFBCSPNet
    assert resolve_backbone_class("shallowconvnet") is ShallowFBCSPNet
    assert resolve_backbone_class("conformer") is EEGConformer
    assert resolve_backbone_class("EEGVID") is EEGVIDEncoder
    assert resolve_backbone_class("TIDNet") is TIDNet  # an exact braindecode name
    assert resolve_backbone_class("tidnet") is TIDNet
    assert resolve_backbone_class(TIDNet) is TIDNet


def test_unknown_name_lists_candidates():
    with pytest.raises(ValueError, match=r"Unknown backbone 'EEGNetz'.*EEGNet"):
        resolve_backbone_class("EEGNetz")
    with pytest.raises(TypeError, match="not a torch.nn.Module"):
        resolve_backbone_class(dict)
    with pytest.raises(TypeError):
        resolve_backbone_class(3)


# ---------------------------------------------------------------- building


def test_build_from_class_and_name_with_kwargs():
    from braindecode.models import ShallowFBCSPNet

    a = build_backbone(
        ShallowFBCSPNet, n_chans=3, n_outputs=2, n_times=250, module_kwargs={"n_filters_time": 7}
    )
    b = build_backbone("shallow", n_chans=3, n_outputs=2, n_times=250)
    assert isinstance(a, ShallowFBCSPNet) and isinstance(b, ShallowFBCSPNet)
    assert a.n_filters_time == 7 and b.n_filters_time == 40
    assert (a.n_chans, a.n_times, a.n_outputs) == (3, 250, 2)
    with pytest.raises(ValueError, match="n_chans"):
        build_backbone("shallow", n_chans=3, n_outputs=2, n_times=250, module_kwargs={"n_chans": 4})


def test_build_passes_only_accepted_signal_args():
    class NoSignal(nn.Module):  # accepts none of sfreq / chs_info / input_window_seconds
        def __init__(self, n_chans, n_outputs, width=4):
            super().__init__()
            self.body = nn.Conv1d(n_chans, width, 3)
            self.final_layer = nn.Linear(width, n_outputs)

        def forward(self, x):
            return self.final_layer(self.body(x).mean(-1))

    model = build_backbone(
        NoSignal, n_chans=3, n_outputs=2, n_times=50, sfreq=100.0, module_kwargs={"width": 5}
    )
    assert model.body.out_channels == 5


def test_build_from_instance_copies_and_checks():
    from braindecode.models import EEGNet

    inst = EEGNet(n_chans=4, n_outputs=2, n_times=256)
    before = {k: v.clone() for k, v in inst.state_dict().items()}
    head = inst.final_layer
    built = build_backbone(inst, n_chans=4, n_outputs=2, n_times=256)
    assert built is not inst and isinstance(built, EEGNet)
    assert inst.final_layer is head
    with torch.no_grad():
        next(built.parameters()).add_(1.0)
    for k, v in inst.state_dict().items():
        torch.testing.assert_close(v, before[k])
    with pytest.raises(ValueError, match=r"n_chans=4 \(data: 3\)"):
        build_backbone(inst, n_chans=3, n_outputs=2, n_times=256)
    with pytest.raises(ValueError, match="n_outputs"):
        build_backbone(inst, n_chans=4, n_outputs=5, n_times=256)
    with pytest.raises(ValueError, match="module_kwargs"):
        build_backbone(inst, n_chans=4, n_outputs=2, n_times=256, module_kwargs={"F1": 4})


@pytest.mark.parametrize(
    ("n_times", "expected"),
    [(1000, {}), (441, {}), (250, (10, 2)), (256, (10, 2)), (151, (10, 2)), (128, (8, 2))],
)
def test_deep4_length_rule(n_times, expected):
    params = adapt_deep4_lengths(n_times)
    if expected == {}:
        assert params == {}
        return
    filt, pool = expected
    assert params["filter_time_length"] == params["filter_length_4"] == filt
    assert params["pool_time_length"] == params["pool_time_stride"] == pool


@pytest.mark.parametrize("n_times", [250, 256, 128])
def test_deep4_adapted_and_warned_once(n_times):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        model = build_backbone("deep4", n_chans=3, n_outputs=2, n_times=n_times)
    ours = [w for w in caught if "Deep4Net's default lengths" in str(w.message)]
    assert len(ours) == 1
    # braindecode's own (pool-destroying) rescaling did not fire
    assert not any("smaller than the minimum" in str(w.message) for w in caught)
    assert model._get_min_n_times() <= n_times
    assert model.pool_time_stride == 2  # four blocks of real down-sampling kept
    assert model(_x(3, n_times)).shape == (2, 2)


def test_deep4_user_lengths_are_respected():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        model = build_backbone(
            "Deep4Net",
            n_chans=3,
            n_outputs=2,
            n_times=250,
            module_kwargs={
                "filter_time_length": 5,
                "filter_length_2": 5,
                "filter_length_3": 5,
                "filter_length_4": 5,
            },
        )
    assert not any("Deep4Net's default lengths" in str(w.message) for w in caught)
    assert model.pool_time_stride == 3 and model.filter_length_2 == 5


# ---------------------------------------------------------------- adapters


def test_latent_adapter_flattens():
    adapter = LatentAdapter(16 * 7, 5)
    assert adapter(torch.randn(3, 16, 1, 7)).shape == (3, 5)


def test_atcnet_every_head_slot_maps_to_the_latent():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = build_backbone("ATCNet", n_chans=3, n_outputs=2, n_times=250)
    adapted, head = attach_latent_adapter(model, LATENT, n_chans=3, n_times=250)
    assert isinstance(head, nn.ModuleList)
    assert isinstance(adapted.final_layer, nn.ModuleList)
    assert len(adapted.final_layer) == len(head)
    assert all(isinstance(a, LatentAdapter) for a in adapted.final_layer)


def test_eegvid_head_is_identity_when_latent_matches():
    enc = EEGVIDEncoder(n_outputs=2, n_chans=3, n_times=64, latent_dim=16, emb_dim=16, n_heads=2)
    adapted, head = attach_latent_adapter(enc, 16, n_chans=3, n_times=64)
    assert isinstance(adapted.final_layer, nn.Identity) and isinstance(head, nn.Linear)
    adapted.eval()
    x = _x(3, 64)
    torch.testing.assert_close(adapted(x), adapted.features(x))
    other, _ = attach_latent_adapter(enc, 6, n_chans=3, n_times=64)
    assert isinstance(other.final_layer, LatentAdapter) and other.final_layer.in_features == 16


class _LogSoftmaxNet(nn.Module):
    """A model whose head ends with LogSoftmax, as some braindecode models did."""

    def __init__(self, n_chans=3, n_outputs=2):
        super().__init__()
        self.body = nn.Sequential(nn.Conv1d(n_chans, 4, 5), nn.ELU())
        self.final_layer = nn.Sequential(
            nn.Flatten(), nn.LazyLinear(n_outputs), nn.LogSoftmax(dim=1)
        )

    def forward(self, x):
        return self.final_layer(self.body(x))


def test_softmax_in_head_is_not_applied_to_latent():
    model = _LogSoftmaxNet()
    model(_x(3, 40))  # materialise the lazy layer
    adapted, head = attach_latent_adapter(model, 6, n_chans=3, n_times=40)
    assert adapted.final_layer.in_features == 4 * 36
    z = adapted(_x(3, 40))
    assert not torch.allclose(z.exp().sum(1), torch.ones(2))
    torch.testing.assert_close(z, adapted.final_layer(adapted.body(_x(3, 40))))


def test_model_without_final_layer_errors():
    with pytest.raises(ValueError, match="final_layer"):
        attach_latent_adapter(nn.Linear(3, 2), 4, n_chans=3, n_times=10)

    class Unused(nn.Module):
        def __init__(self):
            super().__init__()
            self.final_layer = nn.Linear(2, 2)

        def forward(self, x):
            return x.mean(-1)[:, :2]

    with pytest.raises(ValueError, match="does not pass through final_layer"):
        attach_latent_adapter(Unused(), 4, n_chans=3, n_times=10)
