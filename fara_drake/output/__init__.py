"""What a run leaves behind: atomically written files, figures, Meshcat recordings.

The figure and recording names are loaded on first use (PEP 562), so a command that
refuses its input or writes no figure does not pay for matplotlib's import."""

from .results import atomic_write_bytes, atomic_write_text, read_timeseries, write_run

_LAZY = {"save": "plotting", "subplots": "plotting", "write_recording": "recording"}

__all__ = [
    "atomic_write_bytes",
    "atomic_write_text",
    "write_run",
    "read_timeseries",
    "save",
    "subplots",
    "write_recording",
]


def __getattr__(name: str):
    if name in _LAZY:
        from importlib import import_module

        return getattr(import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
