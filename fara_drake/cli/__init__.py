"""The `fara-drake` command line: parses arguments, composes the library, writes files and
shows progress. `main` is the entry point (exit codes in README.md)."""

from .main import main

__all__ = ["main"]
