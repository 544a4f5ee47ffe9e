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


def machine_info() -> dict:
    """Return the host, platform, CPU count and, if torch is imported, its device.

    Returns
    -------
    dict
        ``host``, ``platform``, ``python``, ``cpu_count``, ``processor`` and,
        when torch is installed, ``cuda`` (the first GPU's name or ``None``).
    """
    info = {
        "host": platform.node(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "cpu_count": os.cpu_count(),
        "processor": platform.processor() or platform.machine(),
    }
    try:
        import torch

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
