"""`fara-drake arm MODEL`: a first look at an arm, and `--write-scenario FILE`; and the TDE
check that `run` makes before A5 or A5R (fara_drake/plant/tde_design.py). Prints what the
library computes."""

from __future__ import annotations

import contextlib
import math
from pathlib import Path

from .options import package_arg


def add_arm_parser(sub) -> None:
    arm = sub.add_parser(
        "arm",
        help="a first look at an arm (URDF, SDFormat, MJCF), and a "
        "scenario on which every method runs",
    )
    arm.add_argument("model", help="the arm's file (or a package:// URL)")
    arm.add_argument(
        "--write-scenario",
        metavar="FILE",
        help="write a scenario sized to the arm (TOML, every choice commented)",
    )
    arm.add_argument(
        "--package-path",
        action="append",
        default=[],
        metavar="NAME=DIR",
        help="a package of package:// URLs (repeatable); also [arm] packages, ROS_PACKAGE_PATH",
    )
    arm.add_argument(
        "--hold",
        action="append",
        default=[],
        metavar="JOINT=ANGLE",
        help="hold a URDF joint fixed at ANGLE rad (repeatable); the methods control the others",
    )
    arm.add_argument(
        "--base-link",
        default="",
        metavar="LINK",
        help="the link to weld to the world (default: the model's own weld, or its one root link)",
    )


def cmd_arm(args) -> int:
    from ..config.arm_scenario import ArmScenario
    from ..output.results import atomic_write_text, check_output_dir
    from ..plant.arm_inspect import inspect_arm
    from ..plant.model import ArmSpec

    packages = tuple(package_arg(p) for p in args.package_path)
    model = args.model if "://" in args.model else str(Path(args.model).resolve())
    arm = ArmSpec(urdf=model, base_link=args.base_link, packages=packages, hold=tuple(args.hold))
    if args.write_scenario:
        check_output_dir(Path(args.write_scenario).resolve().parent, "--write-scenario")
        check_scenario_target(args.write_scenario)
    report = inspect_arm(arm)
    for line in report_lines(report):
        print(line)
    if not report.fully_actuated and not args.write_scenario:
        return 0
    built = ArmScenario(arm)  # refuses an underactuated arm, naming the joint
    for line in design_lines(built):
        print(line)
    if args.write_scenario:
        text = built.toml()
        from ..config.documents import parse_toml
        from ..config.scenario import from_dict

        from_dict(parse_toml(text, "the written scenario"), source="the written scenario")
        atomic_write_text(args.write_scenario, text)
        print(f"wrote {args.write_scenario}")
    return 0


def check_scenario_target(path: str) -> None:
    """`--write-scenario FILE` replaces only a file that `arm` wrote (its first line starts
    with `WRITTEN_BY`); a folder, any other file or one it cannot read is refused (UsageError)
    before any work. No flag forces it: the user removes the file or chooses another path."""
    from ..config.arm_scenario import WRITTEN_BY
    from ..errors import UsageError

    file, show = Path(path), f"--write-scenario {path!r}"
    if file.is_dir():
        raise UsageError(f"{show}: is a folder; give the path of a .toml file to write")
    if not file.exists():
        return
    first = b""
    if file.is_file():  # never opens a FIFO or a device
        with contextlib.suppress(OSError), file.open("rb") as stream:
            first = stream.read(len(WRITTEN_BY.encode()))
    if not first.startswith(WRITTEN_BY.encode()):
        raise UsageError(
            f"{show}: an existing file that `fara-drake arm` did not write (its first line "
            f"does not start with {WRITTEN_BY.strip()!r}); remove it or choose another path"
        )


def report_lines(report) -> list[str]:
    rows = [
        f"arm {report.source}: {len(report.joints)} moving joints"
        + (f", welds {', '.join(report.fixed)}" if report.fixed else ""),
        f"{'joint':<24} {'type':<9} {'lower':>8} {'upper':>8} {'vel':>7} {'effort':>8} "
        f"{'rotor':>9} {'gear':>6} {'damping':>8} {'|g| max':>9}",
    ]
    for j, g in zip(report.joints, report.gravity_peak, strict=True):
        rows.append(
            f"{j.name[:24]:<24} {j.kind:<9} {_n(j.lower):>8} {_n(j.upper):>8} "
            f"{_n(j.velocity):>7} {_n(j.effort) if j.actuated else 'none':>8} "
            f"{j.rotor_inertia:>9.3g} {j.gear_ratio:>6.3g} {j.damping:>8.3g} "
            f"{g:>9.3g}" + ("  > effort!" if j.actuated and g > j.effort else "")
        )
    low, high = report.eigenvalues
    rows.append(
        f"H(q) eigenvalues over the joint-limit box: {low:.3g} to {high:.3g} kg m^2 "
        f"(ratio {high / low:.3g})"
    )
    if report.fully_actuated:
        rows.append("fully actuated: yes")
    else:
        rows.append(
            f"fully actuated: no ({', '.join(report.unactuated)} without an actuator): "
            f"the methods cannot drive this arm"
        )
    return rows


def design_lines(built) -> list[str]:
    from ..plant.tde_design import TDE_MARGIN

    d = built.design
    rows = [
        f"TDE design (Remark 5) on the written scenario's motion: Hbar = "
        f"({', '.join(f'{x:.4g}' for x in d.hbar)})",
        f"  worst ||I - H(q)^-1 Hbar||_2 = {d.check.worst:.4f} at {d.check.where()}; "
        f"margin <= {TDE_MARGIN}: {'met' if d.check.meets_margin else 'NOT met'}",
    ]
    if built.shortfall is not None:
        rows.append(f"  why: {built.shortfall.text()}")
    return rows + a1_lines(built)


def a1_lines(built) -> list[str]:
    from ..config.arm_scenario import a1_band
    from ..sim.run_checks import as_3g

    sc, gains = built.scenario, built.gains["A1"]
    band = a1_band(gains["M0"], gains["C0"], sc.model_uncertainty, sc.control_period)
    return [
        f"A1 (eqs 45-46) sized to the uncertainty rho = ({as_3g(built.rho)}) rad/s^2: "
        f"M0 = ({as_3g(gains['M0'])}), C0 = ({as_3g(gains['C0'])})",
        f"  the sampled sign term's band c M0 T / (2 C0) = ({as_3g(band)}) rad",
    ]


def _n(x: float) -> str:
    return f"{x:.3g}" if math.isfinite(x) else ("-inf" if x < 0 else "inf")
