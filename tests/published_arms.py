"""Where the published arms are: Drake's Pendulum and Acrobot from the installed wheel, and
the Kinova Jaco and Unitree Z1 URDFs in `../shared/arms/` beside the repository (CI clones
the repository with shared/ beside it; in a git worktree, beside the main checkout)."""

from __future__ import annotations

import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
JACO = "kinova_jaco_j2s7s300_arm.urdf"
Z1 = "unitree_z1.urdf"


def shared_arms_dir() -> Path | None:
    """../shared/arms beside the repository root (or beside the main checkout of a git
    worktree), or None where there is none."""
    candidates = [ROOT.parent / "shared" / "arms"]
    try:
        common = subprocess.run(
            ["git", "rev-parse", "--git-common-dir"],
            cwd=ROOT,
            capture_output=True,
            text=True,
            timeout=10,
        ).stdout.strip()
        if common:
            candidates.append((ROOT / common).resolve().parent.parent / "shared" / "arms")
    except (OSError, subprocess.SubprocessError):
        pass
    return next((c for c in candidates if (c / Z1).is_file() and (c / JACO).is_file()), None)


def drake_example(name: str) -> str:
    from pydrake.common import FindResourceOrThrow

    return FindResourceOrThrow(f"drake/examples/{name}")


def published_arms() -> dict[str, str | None]:
    """{label: path, or None where the shared folder is absent}."""
    shared = shared_arms_dir()
    return {
        "pendulum": drake_example("pendulum/Pendulum.urdf"),
        "acrobot": drake_example("acrobot/Acrobot.urdf"),
        "jaco": str(shared / JACO) if shared else None,
        "z1": str(shared / Z1) if shared else None,
    }


SKIP_REASON = f"the published arms folder ../shared/arms (beside {ROOT}) is absent ({JACO}, {Z1})"
