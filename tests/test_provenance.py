"""What a result records about the machine that produced it."""

from __future__ import annotations

import builtins

import torch

from skeegvid import _provenance
from skeegvid._provenance import machine_info, provenance


def test_the_machine_names_its_cpu_and_torch_kernels():
    info = machine_info()
    # a 1-thread run repeats bit for bit on one kind of CPU only: say which
    assert info["cpu_capability"] == torch.backends.cpu.get_cpu_capability()
    assert info["cpu_count"] >= 1 and info["python"]
    assert "cpu" in info
    assert provenance(threads=1)["machine"] == info


def test_no_cpuinfo_is_no_error(monkeypatch):
    def no_file(*args, **kwargs):
        raise FileNotFoundError("/proc/cpuinfo")

    monkeypatch.setattr(builtins, "open", no_file)
    assert _provenance._cpu_model() is None
