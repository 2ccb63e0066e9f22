"""The `fara-drake` command line: parses arguments, composes the library, writes files and
shows progress. `main` is the entry point (exit codes in README.md); its commands are
imported with Ctrl-C held (startup.py), so an early Ctrl-C is said as any later one."""

from .startup import hold_interrupts, release_interrupts

hold_interrupts()
try:
    from .main import main
finally:
    release_interrupts()

__all__ = ["main"]
