"""tools/hardware_timing.py: several rates in one call, and the highest rate with deadline
misses below 1 %."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

TOOL = Path(__file__).resolve().parents[2] / "tools" / "hardware_timing.py"


def tool():
    import importlib.util

    spec = importlib.util.spec_from_file_location("hardware_timing", TOOL)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def record(method, rate, missed, total=3000, exits=(0, 0)):
    timing = {"deadline_misses": {"count": missed, "total": total, "fraction": missed / total}}
    return {
        "method": method,
        "rate_hz": rate,
        "plant_exit": exits[0],
        "serve_exit": exits[1],
        "arm": {"timing": timing},
    }


def test_the_highest_rate_below_one_percent_of_misses():
    """A5R: 0.5 % at 500 Hz, 0.9 % at 1 kHz, 4 % at 2 kHz: 1 kHz. A4: 29 of 3000
    (0.97 %) at 1 kHz but the plant stopped (exit 1), 30 of 3000 (exactly 1 %) at 500 Hz:
    none. A5: no record of the arm: none."""
    results = [
        record("A5R", 500.0, 15),
        record("A5R", 1000.0, 27),
        record("A5R", 2000.0, 120),
        record("A4", 1000.0, 29, exits=(1, 0)),
        record("A4", 500.0, 30),
        {"method": "A5", "rate_hz": 500.0, "plant_exit": 2, "serve_exit": 2, "arm": None},
    ]
    assert tool().highest_rates(results) == {"A5R": 1000.0, "A4": None, "A5": None}


def test_rates_are_read_as_a_comma_separated_list():
    t = tool()
    assert t.rates("500,1000,2000") == [500.0, 1000.0, 2000.0]
    for bad in ("", "500,,1000", "fast", "-500", "inf"):
        with pytest.raises(Exception, match="expected positive rates in Hz"):
            t.rates(bad)
    # 2 kHz: a quarter-period step; A5R keeps Table 1's j = 1 ms (2 periods), P = 2 ms
    assert t.rate_settings(2000.0, "A5R") == [
        "--set",
        "control_period=0.0005",
        "--set",
        "simulator.max_step_size=0.000125",
    ]


@pytest.mark.slow
def test_two_rates_in_one_call(tmp_path):
    """A real call: A4 at 500 Hz and 1 kHz, 2 s sessions (about a minute)."""
    out = tmp_path / "timing.json"
    done = subprocess.run(
        [sys.executable, str(TOOL), "--methods", "A4", "--rates", "500,1000"]
        + ["--duration", "2", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr
    record = json.loads(out.read_text())
    assert [s["rate_hz"] for s in record["sessions"]] == [500.0, 1000.0]
    assert "A4: misses below 1 % at" in done.stdout
    assert set(record["highest_rate_below_1_percent"]) == {"A4"}
