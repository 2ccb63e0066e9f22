"""Markdown tables, as the reports write them: a head row, a rule, one row a line."""

from __future__ import annotations


def table(head: list[str], rows) -> list[str]:
    """The lines of a Markdown table of `head` and `rows` (lists of cells, as text)."""
    lines = ["| " + " | ".join(head) + " |", "|---" * len(head) + "|"]
    return lines + ["| " + " | ".join(row) + " |" for row in rows]
