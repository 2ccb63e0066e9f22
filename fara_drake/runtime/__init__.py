"""Where work runs: the process pool (or a Dask cluster), crash-proof workers, progress."""

from .pool import Executor, process_pool
from .progress import MessageProgress, Progress

__all__ = ["Executor", "process_pool", "MessageProgress", "Progress"]
