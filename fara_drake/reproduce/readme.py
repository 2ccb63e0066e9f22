"""The README's headline table and figures, regenerated from a reproduce run."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

from ..controllers import PAPER_METHODS
from ..errors import InputError
from ..output.results import atomic_write_text
from ..paper.values import PAPER_IAE, PAPER_RMSE

START, END = "<!-- headline:start -->", "<!-- headline:end -->"
README_FIGURES = ("fig01_fixed_time.png", "fig13_error_joint3_sinusoidal.png")


def headline_table(results) -> str:
    """RMSE and IAE per method and joint for both cases, with measured/paper ratios."""
    lines = [
        "| case | method | RMSE j1 (rad) | j2 | j3 | IAE j1 (rad s) | j2 | j3 "
        "| RMSE / paper | IAE / paper |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in results.values():
        if r.spec.label not in PAPER_METHODS:
            continue
        case, m = r.spec.case, r.spec.label
        rr = [a / b for a, b in zip(r.metrics.rmse, PAPER_RMSE[case][m])]
        ri = [a / b for a, b in zip(r.metrics.iae, PAPER_IAE[case][m])]
        lines.append(
            f"| {case} | {m} | "
            + " | ".join(f"{x:.3e}" for x in r.metrics.rmse)
            + " | "
            + " | ".join(f"{x:.3e}" for x in r.metrics.iae)
            + " | "
            + f"{min(rr):.2g}-{max(rr):.2g} | {min(ri):.2g}-{max(ri):.2g} |"
        )
    return "\n".join(lines)


def check_markers(readme, text: str, error=InputError, field: str = "") -> None:
    """Raises `error` unless `text` (of the file `readme`) has a START ... END block for
    `update_readme` to replace; `field` names the option that gave the file."""
    start = text.find(START)
    if start < 0 or text.find(END, start) < 0:
        named = f"{field} {str(readme)!r}" if field else str(readme)
        raise error(f"{named}: no {START} ... {END} block to replace")


def update_readme(readme, done) -> None:
    """Replaces the block between the headline markers and copies the two figures to
    docs/figures/, next to the README."""
    readme = Path(readme)
    report_dir = Path(done["report"]).parent
    target = readme.parent / "docs" / "figures"
    target.mkdir(parents=True, exist_ok=True)
    for name in README_FIGURES:
        shutil.copyfile(report_dir / "figures" / name, target / name)
    wall = done["wall"]
    block = "\n".join(
        [
            START,
            f"Measured by `fara-drake reproduce` ({wall:.0f} s wall on a 2-core machine); "
            "the paper's values and every other table are in the report.",
            "",
            headline_table(done["results"]),
            "",
            *(f"![{name}](docs/figures/{name})" for name in README_FIGURES),
            END,
        ]
    )
    text = readme.read_text()
    check_markers(readme, text)
    text = re.sub(re.escape(START) + ".*?" + re.escape(END), lambda _: block, text, flags=re.S)
    atomic_write_text(readme, text)
