"""Process-level settings: torch threads and the known-harmless third-party warnings.

A library must not change its user's warning state, so the filters are never
installed at import: :func:`known_warnings_hidden` applies them around the
calls that warn (the braindecode import, model construction, MOABB's data
loading) and restores the caller's filters afterwards; the ``skeegvid``
command (:func:`skeegvid.cli.main`) applies them while it runs.

Kept light: torch is imported only inside the thread helpers.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = [
    "KNOWN_HARMLESS_WARNINGS",
    "TorchThreads",
    "install_warning_filters",
    "known_warnings_hidden",
    "set_torch_threads",
]

#: ``(message regex, module regex, why it is harmless)`` of each warning that
#: :func:`install_warning_filters` hides. ``message`` matches the start of the
#: warning's text, ``module`` the module the warning is attributed to: MNE's
#: ``mne.utils.warn``, which braindecode uses too, reports every warning as
#: module ``"mne"`` (while naming the caller's file), so those filters say ``mne``.
KNOWN_HARMLESS_WARNINGS: tuple[tuple[str, str, str], ...] = (
    (
        r"Montage name 'standard_10(20|05)' is deprecated",
        r"mne$",
        "MNE 1.13 renamed its standard montages; braindecode's EEGPT module builds one at "
        "import time (every braindecode model import) and MOABB's FakeDataset another. "
        "MNE maps the old name to the new one.",
    ),
    (
        r"Parameter 'final_layer_with_constraint=False' is deprecated",
        r"mne$",
        "braindecode 1.8 EEGNet warns on its own default; skeegvid replaces that layer.",
    ),
    (
        r"The inplace keyword in DataFrame\.set_index is deprecated",
        r"(wfdb|mne|moabb|braindecode)(\.|$)",
        "pandas 3 deprecates set_index(inplace=True), which wfdb (imported by braindecode) "
        "and MNE's epochs metadata still use; the result is the same.",
    ),
)


def install_warning_filters() -> None:
    """Hide the third-party warnings that skeegvid knows to be harmless.

    Each filter matches one message (see :data:`KNOWN_HARMLESS_WARNINGS`)
    and, where the warning is attributed to a known module, that module
    too; no category is ignored as a whole. Safe to call repeatedly
    (``warnings`` drops duplicate filters). Filters added later, e.g. by
    ``warnings.simplefilter("error")``, take precedence as usual; the
    ``-W`` option of Python does not, because it is applied at start-up.
    """
    for message, module, _why in KNOWN_HARMLESS_WARNINGS:
        warnings.filterwarnings("ignore", message=message, module=module)


@contextmanager
def known_warnings_hidden() -> Iterator[None]:
    """Hide the known-harmless warnings inside the block; take the filters out after it.

    Only the filters this block added are removed at its end (one the caller
    had installed already stays), and every other filter stays as it is: the
    caller's own (an ``"error"`` filter still raises on any other warning)
    and those a library installs while it is imported inside the block. So,
    unlike :class:`warnings.catch_warnings`, it can wrap a first import.
    Like it, it is not thread-safe.

    Yields
    ------
    None
    """
    before = list(warnings.filters)
    install_warning_filters()
    added = [f for f in warnings.filters if f not in before]
    try:
        yield
    finally:
        for item in added:
            if item in warnings.filters:
                warnings.filters.remove(item)
        # What warnings.filterwarnings does after a change (so caches see the removal).
        getattr(warnings, "_filters_mutated", lambda: None)()


def set_torch_threads(n_threads: int | None) -> int:
    """Set torch's intra-op threads and return the previous number.

    Parameters
    ----------
    n_threads : int or None
        Threads to use (>= 1); ``None`` leaves torch's setting as it is.

    Returns
    -------
    int
        The number of threads before the call.
    """
    import torch

    previous = torch.get_num_threads()
    if n_threads is not None:
        n_threads = int(n_threads)
        if n_threads < 1:
            raise ValueError(f"the number of threads must be >= 1, got {n_threads}.")
        torch.set_num_threads(n_threads)
    return previous


class TorchThreads:
    """Context manager that sets torch's threads and restores them afterwards.

    Parameters
    ----------
    n_threads : int or None
        Threads inside the block; ``None`` keeps torch's setting.

    Attributes
    ----------
    n_threads_ : int
        The number of threads in effect inside the block.

    Examples
    --------
    >>> import torch
    >>> before = torch.get_num_threads()
    >>> with TorchThreads(1) as threads:
    ...     threads.n_threads_
    1
    >>> torch.get_num_threads() == before
    True
    """

    def __init__(self, n_threads: int | None = 1):
        self.n_threads = n_threads

    def __enter__(self) -> TorchThreads:
        import torch

        self._previous = set_torch_threads(self.n_threads)
        self.n_threads_ = torch.get_num_threads()
        return self

    def __exit__(self, *exc_info) -> None:
        set_torch_threads(self._previous)
