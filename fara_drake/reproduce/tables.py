"""tables/*.csv from the runs just made, and the accessors REPORT.md shares with them:
the cases, methods and joints run, the paper's values, A5's bounds."""

from __future__ import annotations

import csv
import io

import numpy as np

from ..paper.fixed_time import a5_settling_bounds
from ..paper.values import PAPER_IAE, PAPER_RMSE, TABLE_NUMBERS
from ..sim.simulation import resolve_params

PAPER = {"rmse": PAPER_RMSE, "iae": PAPER_IAE}


def fmt(x) -> str:
    return "n/a" if x is None or not np.isfinite(x) else f"{x:.4e}"


def fmt_time(x) -> str:
    return "never" if x is None or not np.isfinite(x) else f"{x:.3f}"


def csv_text(header, rows) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    writer.writerows(rows)
    return buffer.getvalue()


def cases_of(results):
    return list(dict.fromkeys(r.spec.case for r in results.values()))


def labels_of(results, case):
    return [r.spec.label for r in results.values() if r.spec.case == case]


def joints_of(results) -> int:
    return next(iter(results.values())).trajectory.q.shape[1]


def joint_columns(prefix, n) -> list[str]:
    return [f"{prefix}{i}" for i in range(1, n + 1)]


def paper_values(key, case, label, n):
    """The paper's per-joint values, or None where it has none (or not for n joints)."""
    values = PAPER[key].get(case, {}).get(label)
    return values if values is not None and len(values) == n else None


def a5_bounds(results):
    """A5's bounds (eqs 25, 43, 44) with the A5 parameters the runs' scenario gives, on its
    number of joints."""
    scenario = next(iter(results.values())).trajectory.scenario
    return a5_settling_bounds(resolve_params(scenario, "A5"), scenario.num_joints)


def paper_table_csv(results, key, case) -> str:
    """Table 2-5 as CSV: measured, paper and measured/paper per joint."""
    rows, n = [], joints_of(results)
    for label in labels_of(results, case):
        measured = getattr(results[f"{case}-{label}"].metrics, key)
        paper = paper_values(key, case, label, n) or (None,) * n
        ratio = [m / p if p else None for m, p in zip(measured, paper)]
        rows.append([label, *map(repr, measured), *paper, *ratio])
    header = ["method"] + [c for k in ("measured", "paper", "ratio") for c in joint_columns(k, n)]
    return csv_text(header, [[("" if v is None else v) for v in row] for row in rows])


def convergence_rows(results, case):
    return [
        [label, *results[f"{case}-{label}"].metrics.convergence_time]
        for label in labels_of(results, case)
    ]


def effort_rows(results, case):
    rows = []
    for label in labels_of(results, case):
        m = results[f"{case}-{label}"].metrics
        rows.append([label, *m.chattering, *m.max_abs_torque, *m.max_torque_time])
    return rows


def write_tables(results, fig1, write) -> None:
    """tables/*.csv; `write(relative_path, text)` stores one file."""
    for case in cases_of(results):
        for key in ("rmse", "iae"):
            number = TABLE_NUMBERS.get((key, case))
            name = f"table{number}_{key}_{case}" if number else f"{key}_{case}"
            write(f"tables/{name}.csv", paper_table_csv(results, key, case))
        write(f"tables/convergence_{case}.csv", convergence_csv(results, case))
        write(f"tables/chattering_peak_{case}.csv", effort_csv(results, case))
    write("tables/a5_bounds.csv", a5_bounds_csv(results))
    write("tables/figure1_settling.csv", figure1_csv(fig1))


def convergence_csv(results, case) -> str:
    n = joints_of(results)
    return csv_text(
        ["method"] + [f"{c}_s" for c in joint_columns("joint", n)],
        [[r[0], *map(repr, r[1:])] for r in convergence_rows(results, case)],
    )


def effort_csv(results, case) -> str:
    n = joints_of(results)
    return csv_text(
        ["method"] + [c for k in ("chattering", "peak", "peak_time") for c in joint_columns(k, n)],
        [[r[0], *map(repr, r[1:])] for r in effort_rows(results, case)],
    )


def a5_bounds_csv(results) -> str:
    bounds, n = a5_bounds(results), joints_of(results)
    return csv_text(
        ["joint", "sliding_eq25_s", "reaching_eq43_s", "total_s"],
        [
            [
                i + 1,
                repr(float(bounds.sliding[i])),
                repr(float(bounds.reaching[i])),
                repr(float(bounds.total[i])),
            ]
            for i in range(n)
        ]
        + [["T_max_eq44", "", "", repr(float(bounds.t_max))]],
    )


def figure1_csv(fig1) -> str:
    return csv_text(
        ["r0"] + [f"{k}_s" for k in fig1] + [f"{k}_bound_s" for k in fig1],
        [
            [r0]
            + [repr(fig1[k]["runs"][r0].settling_time) for k in fig1]
            + [repr(fig1[k]["bound"]) for k in fig1]
            for r0 in next(iter(fig1.values()))["runs"]
        ],
    )
