"""The table `run`, `serve` and `plant` print (output/run_table.py), on metrics written by
hand: each column in its place, the marks and the warning lines naming the joints."""

from __future__ import annotations

import math

from fara_drake.output.run_table import format_table
from fara_drake.sim.metrics import Metrics

M = Metrics(
    rmse=[1.25e-8, 3.0e-3],
    iae=[0.5, 2.0],
    convergence_time=[0.25, math.nan],
    chattering=[1e-2, 4.0],
    max_abs_torque=[12.345, 2.5e6],
    max_torque_time=[0.002, 1.5],
)


def test_the_plain_table_has_one_row_per_joint():
    lines = format_table(M).splitlines()
    assert lines[0].split() == [
        "joint", "RMSE", "rad", "IAE", "rad", "s", "conv", "s", "chatter", "Nm", "peak", "Nm",
        "at", "s",
    ]  # fmt: skip
    assert lines[1].split() == [
        "1", "1.2500e-08", "5.0000e-01", "0.250", "1.0000e-02", "12.35", "0.002",
    ]  # fmt: skip
    # a convergence never reached reads "never"; a huge torque keeps its column's width
    assert lines[2].split() == [
        "2", "3.0000e-03", "2.0000e+00", "never", "4.0000e+00", "2.500e+06", "1.500",
    ]  # fmt: skip
    assert len(lines) == 3 and len({len(line) for line in lines}) == 1


def test_limits_excursions_and_bounds_add_columns_and_lines():
    limits = {"effort_limit": [100.0, 50.0], "effort_limit_exceeded": [False, True]}
    ranges = {"position_excursion": [0.0, 0.0123], "velocity_excursion": [0.5, 0.0]}
    bounds = {"total": [1.1675, 0.9], "t_max": 1.1675}
    lines = format_table(M, bounds, limits, ranges).splitlines()
    head = lines[0].split()
    assert head[14:] == ["limit", "Nm", "q", "out", "rad", "v", "out", "r/s", "bound", "s"]
    assert lines[1].split()[-4:] == ["100", "0", "0.5", "1.167"]
    assert lines[2].split()[-4:] == ["50!", "0.0123", "0", "0.900"]
    # joint 2 never converged, so the slowest joint's time is "never", with no unit
    assert lines[3] == (
        "T_max (eq 44) = 1.167 s; measured convergence (|e| < 1e-3 rad), slowest joint: never"
    )
    assert lines[4].startswith("warning: the commanded torque exceeds the arm's effort limit on")
    assert "joint(s) 2 (marked !)" in lines[4]
    assert lines[5] == (
        "warning: joint(s) 2 went beyond the arm's position range (column 'q out' / 'v out', "
        "largest 0.0123 rad)"
    )
    assert lines[6] == (
        "warning: joint(s) 1 went beyond the arm's velocity limit (column 'q out' / 'v out', "
        "largest 0.5 rad/s)"
    )
    assert len(lines) == 7


def test_the_slowest_converged_joint_is_named_in_seconds():
    m = Metrics([1.0, 1.0], [1.0, 1.0], [0.25, 0.375], [0.0, 0.0], [1.0, 1.0], [0.0, 0.0])
    bounds = {"total": [1.0, 1.0], "t_max": 1.0}
    assert format_table(m, bounds).splitlines()[-1].endswith("slowest joint: 0.375 s")
