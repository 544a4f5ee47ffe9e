"""What produced a number: package versions, torch threads and the machine.

Recorded next to every result a reader may compare (the demo's
``results.json``, a benchmark's ``results.csv`` and ``invocations.jsonl``), so
that two numbers that differ can be traced to a version, a thread count or a
host. Kept light: nothing heavy is imported to read a version.
"""

from __future__ import annotations

import os
import platform
from importlib import metadata

__all__ = ["PACKAGES", "machine_info", "package_versions", "provenance"]

#: The distributions whose versions change skeegvid's numbers.
PACKAGES: tuple[str, ...] = (
    "skeegvid",
    "torch",
    "braindecode",
    "skorch",
    "scikit-learn",
    "mne",
    "moabb",
    "numpy",
)


def package_versions(packages: tuple[str, ...] = PACKAGES) -> dict[str, str | None]:
    """Return the installed version of each distribution (``None`` if absent).

    Parameters
    ----------
    packages : tuple of str
        Distribution names, as pip spells them.

    Returns
    -------
    dict
        ``{name: version or None}``, in the order of ``packages``.
    """
    out: dict[str, str | None] = {}
    for name in packages:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def _cpu_model() -> str | None:
    """The CPU's model name from ``/proc/cpuinfo`` (Linux), else ``None``."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return None


def machine_info() -> dict:
    """Return the host, platform, CPU and, if torch is imported, its device.

    Returns
    -------
    dict
        ``host``, ``platform``, ``python``, ``cpu_count``, ``processor``,
        ``cpu`` (the CPU model, where the system tells it) and, when torch is
        installed, ``cpu_capability`` (the vector instructions torch's CPU
        kernels use, e.g. ``"AVX2"``) and ``cuda`` (the first GPU's name or
        ``None``). A 1-thread run repeats bit for bit on the same kind of CPU;
        another CPU may round differently, so these say where a result came from.
    """
    info = {
        "host": platform.node(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "cpu_count": os.cpu_count(),
        "processor": platform.processor() or platform.machine(),
        "cpu": _cpu_model(),
    }
    try:
        import torch

        info["cpu_capability"] = torch.backends.cpu.get_cpu_capability()
        info["cuda"] = torch.cuda.get_device_name(0) if torch.cuda.is_available() else None
    except Exception:  # pragma: no cover - torch always installed here
        pass
    return info


def provenance(threads: int | None = None) -> dict:
    """Return everything a result should carry about what produced it.

    Parameters
    ----------
    threads : int or None
        Torch's intra-op thread count in force; ``None`` reads it from torch.

    Returns
    -------
    dict
        ``{"versions": package_versions(), "threads": int, "machine": machine_info()}``.
    """
    if threads is None:
        import torch

        threads = torch.get_num_threads()
    return {"versions": package_versions(), "threads": int(threads), "machine": machine_info()}
