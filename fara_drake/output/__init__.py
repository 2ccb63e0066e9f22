"""What a run leaves behind: atomically written files, figures, Meshcat recordings."""

from .plotting import save, subplots
from .recording import write_recording
from .results import atomic_write_bytes, atomic_write_text, read_timeseries, write_run

__all__ = [
    "atomic_write_bytes",
    "atomic_write_text",
    "write_run",
    "read_timeseries",
    "save",
    "subplots",
    "write_recording",
]
