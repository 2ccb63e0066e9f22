"""fara-drake serve and plant: the LCM link, the driver's safety, timing, and two real
processes over UDP multicast on this machine (docs/hardware.md).

Each two-process test gets its own multicast port (from the test process's pid and a
counter), so tests running at the same time on one machine never hear each other.
"""

from __future__ import annotations

import itertools
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from fara_drake.cli import main
from fara_drake.config.scenario import PAPER_CASES
from fara_drake.errors import InputError
from fara_drake.hardware.link import LinkError, LinkSpec, check_url
from fara_drake.hardware.safety import STOP_NONE, STOP_RANGE, STOP_WATCHDOG, DriverLatch
from fara_drake.hardware.timing import distribution, jitter, misses

_ports = itertools.count()


def unique_url() -> str:
    port = 20000 + (os.getpid() * 37 + next(_ports)) % 40000
    return f"udpm://239.255.76.67:{port}?ttl=0"


# ------------------------------------------------------------------------- the link


@pytest.mark.parametrize(
    "url, says",
    [
        ("bogus://x", "provider 'bogus' is not supported"),
        ("udpm://239.255.76.67:99999?ttl=0", "port must be a whole number from 1 to 65535"),
        ("udpm://10.0.0.1:7667?ttl=0", "'10.0.0.1' is not an IPv4 multicast group"),
        ("udpm://239.255.76.67:7667?ttl=900", "option ttl = '900' must be a whole number from 0"),
        ("udpm://239.255.76.67:7667?tll=0", "unknown option 'tll'"),
        ("localhost:7667", "expected udpm://GROUP:PORT?ttl=0 or memq://"),
    ],
)
def test_a_bad_url_is_refused_naming_what_is_wrong(url, says):
    with pytest.raises(LinkError, match="--lcm") as err:
        check_url(url)
    assert says in str(err.value)


def test_good_urls_and_channels_pass():
    LinkSpec("udpm://239.255.76.67:7667?ttl=0&recv_buf_size=2097152")
    LinkSpec("memq://", "MY_ARM_STATUS", "MY_ARM_COMMAND")


@pytest.mark.parametrize(
    "status, command, says",
    [
        ("has space", "IIWA_COMMAND", "--status-channel 'has space'"),
        ("IIWA_STATUS", "", "--command-channel ''"),
        ("X" * 64, "IIWA_COMMAND", "1 to 63 letters"),
        ("SAME", "SAME", "must differ from --status-channel"),
    ],
)
def test_a_bad_channel_is_refused(status, command, says):
    with pytest.raises(LinkError) as err:
        LinkSpec("memq://", status, command)
    assert says in str(err.value)


@pytest.mark.parametrize(
    "argv",
    [
        ["serve", "--case", "sinusoidal", "--controller", "A4", "--lcm", "udpm://1.2.3.4:7667"],
        ["plant", "--case", "sinusoidal", "--status-channel", "two words"],
        ["plant", "--case", "sinusoidal", "--watchdog", "0.0001"],
        ["plant", "--case", "sinusoidal", "--messages", "kuka"],
        ["serve", "--case", "sinusoidal", "--controller", "A4", "--lost-status", "guess"],
    ],
)
def test_the_commands_refuse_bad_input_in_one_line_with_status_2(argv, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("fara-drake: error: ")


# ------------------------------------------------------------------ driver safety


def latch(watchdog=0.005):
    return DriverLatch(2, 0.001, [10.0, 20.0], [-1.0, -2.0], [1.0, 2.0], watchdog)


WATCH0 = [-1.0, 0.0, 0, 0, 0, 0, 0]


def test_the_latch_holds_the_newest_command_and_counts_its_age():
    d = latch()
    tau, age, watch = d.step(0.0, [1.0, -2.0], 0.0, [0.0, 0.0], WATCH0)
    assert tau == [1.0, -2.0] and age == [0.0] and watch[:2] == [0.0, 0.0]
    # at t = 3 ms the newest command is still the one for t = 1 ms: two periods old
    _, age, watch = d.step(0.003, [1.0, -2.0], 0.001, [0.0, 0.0], watch)
    assert age == [2.0] and watch[6] == 1 and watch[1] == 0.003


def test_a_command_for_a_later_sample_is_not_due_and_the_latch_holds():
    """At the start both first commands (for t_0 and t_1) can be in before the first latch;
    the newest, for t_1, is not due at t_0: the latch holds the first (`DriverLatch.start`),
    and takes the one for t_1 at t_1."""
    d = latch()
    first = [0.0, 0.0, 0, 0, 0, 0, 0]  # start(): the command for t_0 held, latched at 0
    tau, age, watch = d.step(0.0, [3.0, 4.0], 0.001, [0.0, 0.0], first, previous=[1.0, 2.0])
    assert tau == [1.0, 2.0] and age == [0.0] and watch[0] == 0.0
    tau, age, watch = d.step(0.001, [3.0, 4.0], 0.001, [0.0, 0.0], watch, previous=tau)
    assert tau == [3.0, 4.0] and age == [0.0] and watch[:2] == [0.001, 0.001]


def test_the_replay_refuses_a_negative_age():
    from fara_drake.hardware.replay import ReplayLatch

    with pytest.raises(InputError, match=r"ages\[1\] = -1: a latched command is never"):
        ReplayLatch(1, 0.001, [0, -1, 0])


def test_the_latch_clamps_to_the_effort_limits():
    tau, _, watch = latch().step(0.0, [15.0, -25.0], 0.0, [0.0, 0.0], WATCH0)
    assert tau == [10.0, -20.0] and watch[5] == 1


def test_the_watchdog_trips_after_its_time_without_a_new_command_and_stays_tripped():
    d = latch(watchdog=0.005)
    _, _, watch = d.step(0.010, [1.0, 1.0], 0.010, [0.0, 0.0], WATCH0)
    for k in range(11, 15):  # 1..4 ms without a new command: still running
        tau, _, watch = d.step(k * 1e-3, [1.0, 1.0], 0.010, [0.0, 0.0], watch)
        assert watch[2] == STOP_NONE and tau == [1.0, 1.0]
    tau, _, watch = d.step(0.015, [1.0, 1.0], 0.010, [0.0, 0.0], watch)  # 5 ms: trips
    assert watch[2] == STOP_WATCHDOG and watch[3] == 0.015 and tau == [0.0, 0.0]
    tau, _, watch = d.step(0.016, [1.0, 1.0], 0.016, [0.0, 0.0], watch)  # a late command
    assert watch[2] == STOP_WATCHDOG and tau == [0.0, 0.0]


def test_the_range_stop_names_the_joint_that_left_its_range():
    tau, _, watch = latch().step(0.002, [1.0, 1.0], 0.002, [0.5, -2.01], WATCH0)
    assert watch[2] == STOP_RANGE and watch[4] == 2 and tau == [0.0, 0.0]


def test_a_watchdog_shorter_than_a_period_is_refused():
    with pytest.raises(InputError, match="watchdog = 0.0005"):
        latch(watchdog=0.0005)


# ------------------------------------------------------------------------- timing


def test_timing_distributions_by_hand():
    d = distribution([0.001, 0.002, 0.003, np.nan])
    assert d["count"] == 3 and d["p50"] == pytest.approx(2.0) and d["max"] == pytest.approx(3.0)
    assert d["p99"] == pytest.approx(2.98)
    # arrivals at 0, 1.2, 2.0 ms for samples 0, 1, 3 (sample 2 skipped): 0.2 and -1.2 ms
    assert jitter([0.0, 0.0012, 0.0020], [0.0, 0.001, 0.003]) == pytest.approx([2e-4, -1.2e-3])
    assert misses(3, 12) == {"count": 3, "total": 12, "fraction": 0.25}


# ------------------------------------------------------- messages that do not fit


def test_a_status_with_the_wrong_joint_count_is_refused():
    from drake import lcmt_iiwa_status

    from fara_drake.hardware.serve import build_controller_side
    from fara_drake.hardware.serve_loop import ControllerLoop

    scenario = PAPER_CASES["sinusoidal"].replace(duration=2.0)
    link = LinkSpec("memq://")
    parts = build_controller_side(scenario, "A4", None, link)
    loop = ControllerLoop(parts, scenario, link, wait=1.0)
    m = lcmt_iiwa_status()
    m.num_joints = 7
    for name in (
        "joint_position_measured",
        "joint_velocity_estimated",
        "joint_position_commanded",
        "joint_position_ipo",
        "joint_torque_measured",
        "joint_torque_commanded",
        "joint_torque_external",
    ):
        setattr(m, name, [0.0] * 7)
    parts.lcm.Publish(link.status_channel, m.encode())
    with pytest.raises(
        LinkError,
        match="a status on IIWA_STATUS: the message has 7 joints; the scenario's arm has 3",
    ):
        loop.run()


def test_a_command_with_the_wrong_joint_count_is_refused():
    from drake import lcmt_iiwa_command

    from fara_drake.hardware.arm import build_arm, wait_for_command

    link = LinkSpec("memq://")
    parts = build_arm(PAPER_CASES["sinusoidal"].replace(duration=2.0), link)
    m = lcmt_iiwa_command()
    m.num_joints, m.joint_position, m.num_torques, m.joint_torque = 0, [], 2, [0.0, 0.0]
    parts.lcm.Publish(link.command_channel, m.encode())
    with pytest.raises(
        LinkError,
        match="a command on IIWA_COMMAND: the message has 2 joints; the scenario's arm has 3",
    ):
        wait_for_command(parts, parts.diagram.CreateDefaultContext(), link, 1.0)


# ---------------------------------------------------- two processes over multicast

SESSION = 3.0  # s of real time per session


def start(command, url, out, *extra):
    argv = [
        sys.executable,
        "-m",
        "fara_drake.cli",
        command,
        "--case",
        "sinusoidal",
        "--lcm",
        url,
        "--out",
        str(out),
        *extra,
    ]
    return subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def finish(process, timeout=120):
    out, err = process.communicate(timeout=timeout)
    return process.returncode, out, err


def in_process(method, ages=None):
    """The session's loop in one Simulator (fara_drake/hardware/replay.py): the command
    ages `ages` of the session, or all 0 (the in-process run with one period of delay)."""
    from fara_drake.hardware.replay import replay
    from fara_drake.sim.metrics import compute

    scenario = PAPER_CASES["sinusoidal"].replace(duration=SESSION)
    ages = np.zeros(round(SESSION / 1e-3) + 1) if ages is None else ages
    return np.array(compute(replay(scenario, method, ages)).rmse)


def test_the_replay_with_every_command_in_time_is_the_run_with_one_period_of_delay():
    from dataclasses import replace

    from fara_drake.sim.metrics import compute
    from fara_drake.sim.simulation import simulate

    scenario = PAPER_CASES["sinusoidal"].replace(duration=SESSION)
    delayed = scenario.replace(sensors=replace(scenario.sensors, delay=1))
    assert np.array_equal(in_process("A4"), compute(simulate(delayed, "A4")).rmse)


def test_the_replay_holds_the_command_of_the_age_given():
    """As in the diagram: at t_k the latch's update sees the controller's torque before
    that instant's update (the command of t_k-1); over the period it holds the command of
    t_k - a_k T, also at t_k+1 before the next update (where an integrator stage ends)."""
    from fara_drake.hardware.replay import ReplayLatch

    latch = ReplayLatch(1, 0.001, [0, 0, 2, 1])
    context = latch.CreateDefaultContext()
    commands = [10.0, 11.0, 12.0, 13.0]  # the command of t_0, t_1, ...
    held = []
    for k, command in enumerate(commands):
        context.SetTime(k * 1e-3)
        latch.get_input_port().FixValue(context, [commands[k - 1] if k else 0.0])
        context.SetDiscreteState(latch.EvalUniquePeriodicDiscreteUpdate(context))
        latch.get_input_port().FixValue(context, [command])
        held.append(latch.get_output_port().Eval(context)[0])
        if k == 2:  # the period's end, before the update of t_3: still age 2
            context.SetTime(3e-3)
            assert latch.get_output_port().Eval(context)[0] == 10.0
    assert held == [10.0, 11.0, 10.0, 12.0]  # ages 0, 0, 2, 1


OVERLOADED = 20  # periods: a command held this long means the machine stalled a process


@pytest.mark.parametrize(
    "method, messages",
    [
        # Two in the suite, the proposed method and the robust one with the other message
        # set; A4 and A5R on the iiwa's are marked slow (8 s each on 2 cores, both processes
        # busy), and test_lockstep.py holds all four to the in-process run bit for bit.
        pytest.param("A4", "iiwa", marks=pytest.mark.slow),
        ("A5", "iiwa"),  # an expected failure before the stamp fix (docs/hardware.md)
        pytest.param("A5R", "iiwa", marks=pytest.mark.slow),
        ("A5R", "panda"),
    ],
)
def test_two_processes_track_like_the_loop_they_ran(method, messages, tmp_path):
    """`plant` and `serve` over LCM for 3 s. When every command arrives in time the loop
    has one period of delay; the arm records the age of each command it latched, and the
    same loop with those ages run in one Simulator (replay.py; with no miss it is the run
    with sensors.delay = 1) is the reference: the session's RMSE is within 2x of it on
    every joint. So a loaded machine (other users on the 2 cores: 5-45 % of the latches
    missed while this was written) moves both sides of the comparison alike; what remains
    is what the replay does not model, the statuses the controller skipped. A session in
    which a command was held for OVERLOADED periods or more and the driver then stopped
    the arm is reported as an expected failure with its numbers: the machine, not the
    loop, failed then. So is a session in which OVERLOADED statuses or more in a row never
    reached the controller: its memory then sampled an interpolation across a stall,
    which the replay does not model. Isolated lost statuses are judged: interpolated, they
    leave the session on its replay (1.00 with 278 of 3001 lost, docs/hardware.md). Before
    that, a session with more than 1 % lost was an expected failure. The Panda's messages
    (`--messages panda`, on PANDA_STATUS / PANDA_COMMAND) run the same loop."""
    url, both = unique_url(), ("--duration", str(SESSION), "--messages", messages)
    arm = start("plant", url, tmp_path / "arm", *both, "--watchdog", "1")
    ctrl = start(
        "serve", url, tmp_path / "ctrl", *both, "--controller", method, "--stale-periods", "1000"
    )
    (ctrl_rc, ctrl_out, ctrl_err), (arm_rc, arm_out, arm_err) = finish(ctrl), finish(arm)
    rows = np.genfromtxt(tmp_path / "arm" / "timeseries.csv", delimiter=",", names=True)
    arm_metrics = _read(tmp_path / "arm" / "metrics.json")
    missed = arm_metrics["timing"]["deadline_misses"]
    assert missed["count"] == int(np.sum(rows["command_age"][1:] >= 1))
    assert missed["total"] == len(rows) - 1
    if arm_metrics["stopped"] and rows["command_age"].max() >= OVERLOADED:
        pytest.xfail(
            f"{method}: {arm_metrics['stopped']} after a command held "
            f"{rows['command_age'].max():.0f} periods; {missed['count']} of "
            f"{missed['total']} latches missed"
        )
    assert (ctrl_rc, arm_rc) == (0, 0), ctrl_err + arm_err
    assert len(rows) == round(SESSION / 1e-3) + 1
    ctrl_timing = _read(tmp_path / "ctrl" / "metrics.json")["timing"]
    if ctrl_timing["longest_gap_periods"] >= OVERLOADED:
        pytest.xfail(
            f"{method}: {ctrl_timing['lost_statuses']} statuses never reached the "
            f"controller, {ctrl_timing['longest_gap_periods']} in a row (the machine "
            f"stalled it); the replay is not the loop that ran"
        )
    reference = in_process(method, rows["command_age"])
    measured = np.array(arm_metrics["rmse"])
    assert np.all(measured <= 2 * reference), (measured, reference, missed)
    ctrl_metrics = _read(tmp_path / "ctrl" / "metrics.json")
    assert ctrl_metrics["timing"]["compute_ms"]["count"] > 0.5 * len(rows)
    assert "deadline misses" in arm_out and "status to command" in ctrl_out
    assert f"on {url} ({messages.upper()}_STATUS -> {messages.upper()}_COMMAND)" in ctrl_out
    assert "statuses lost" in ctrl_out and "repeated_statuses" in ctrl_metrics["timing"]


def _read(path):
    return json.loads(path.read_text()) if path.exists() else None


def _running(url, *processes, commands=1000, timeout=120.0):
    """Waits until the session is on: `commands` commands heard on the link (a
    subscriber in this process, on the same URL); every process must still be running."""
    from pydrake.lcm import DrakeLcm

    from fara_drake.hardware.link import lcm_url

    lcm, heard = DrakeLcm(lcm_url(url)), []
    lcm.Subscribe("IIWA_COMMAND", heard.append)
    deadline = time.monotonic() + timeout
    while len(heard) < commands and time.monotonic() < deadline:
        lcm.HandleSubscriptions(10)
        for process in processes:
            assert process.poll() is None, process.communicate()
    assert len(heard) >= commands, f"only {len(heard)} commands in {timeout:g} s"


def test_a_killed_controller_trips_the_watchdog_in_its_stated_time(tmp_path):
    """SIGKILL of `serve`: no zero command is sent, the commands just stop. The driver
    stops at the first latch `watchdog` after the last new command (exact in the arm's
    clock); in wall time that is watchdog after the kill, plus up to one period, plus
    what the loaded machine adds: a descheduled arm's clock runs slower than the wall clock,
    so the kill is located in the arm's clock from its timeseries (t_k and the wall time
    at which it was reached), and the trip must come within watchdog + 2 periods of it."""
    url, watchdog = unique_url(), 0.2
    arm = start("plant", url, tmp_path / "arm", "--duration", "20", "--watchdog", str(watchdog))
    ctrl = start("serve", url, tmp_path / "ctrl", "--controller", "A4", "--duration", "20")
    _running(url, arm, ctrl)
    killed = time.monotonic()
    ctrl.send_signal(signal.SIGKILL)
    rc, out, err = finish(arm, timeout=60)
    ctrl.wait(timeout=10)
    assert rc == 1, err
    assert (
        err.strip().splitlines()[-1].startswith("fara-drake: watchdog: no new command for 0.2 s")
    )
    stop = _read(tmp_path / "arm" / "metrics.json")["timing"]["stop"]
    assert stop["kind"] == "watchdog"
    # Exact in the arm's clock from the latch of the last new command; that command may
    # itself have come a period or more late (a loaded machine), which the stamp shows.
    assert stop["time"] - stop["last_command_latched"] == pytest.approx(watchdog, abs=1e-9)
    assert 0 <= stop["last_command_latched"] - stop["last_command_time"] < 0.05
    # The kill in the arm's clock: its timeseries maps each t_k to the wall time it was
    # reached (slower than the wall clock while the loaded machine descheduled it).
    rows = np.genfromtxt(tmp_path / "arm" / "timeseries.csv", delimiter=",", names=True)
    epoch = stop["monotonic"] - stop["wall"]
    t_kill = np.interp(killed, epoch + rows["wall"], rows["t"])
    assert 0 < stop["time"] - t_kill <= watchdog + 2e-3


def test_a_killed_plant_is_reported_as_stale_status(tmp_path):
    url = unique_url()
    arm = start("plant", url, tmp_path / "arm", "--duration", "20")
    ctrl = start(
        "serve",
        url,
        tmp_path / "ctrl",
        "--controller",
        "A4",
        "--duration",
        "20",
        "--stale-periods",
        "200",
    )
    _running(url, arm, ctrl)
    arm.send_signal(signal.SIGKILL)
    rc, _, err = finish(ctrl, timeout=60)
    arm.wait(timeout=10)
    assert rc == 1, err
    assert (
        err.strip()
        .splitlines()[-1]
        .startswith("fara-drake: stale status: no new status on IIWA_STATUS for 0.2 s")
    )
    assert _read(tmp_path / "ctrl" / "metrics.json")["stopped"].startswith("stale status")


def test_ctrl_c_stops_both_with_130_and_writes_nothing(tmp_path):
    url = unique_url()
    arm = start("plant", url, tmp_path / "arm", "--duration", "20")
    ctrl = start("serve", url, tmp_path / "ctrl", "--controller", "A5R", "--duration", "20")
    _running(url, arm, ctrl)
    for process in (ctrl, arm):
        process.send_signal(signal.SIGINT)
    for process in (ctrl, arm):
        rc, _, err = finish(process, timeout=30)
        assert rc == 130 and err.strip().endswith("fara-drake: interrupted"), err
    assert not (tmp_path / "arm").exists() and not (tmp_path / "ctrl").exists()


def test_a_udpm_url_gets_a_receive_buffer_unless_it_sets_one():
    from fara_drake.hardware.link import RECEIVE_BUFFER, lcm_url

    assert (
        lcm_url("udpm://239.255.76.67:7667?ttl=0")
        == f"udpm://239.255.76.67:7667?ttl=0&recv_buf_size={RECEIVE_BUFFER}"
    )
    assert (
        lcm_url("udpm://239.255.76.67:7667")
        == f"udpm://239.255.76.67:7667?recv_buf_size={RECEIVE_BUFFER}"
    )
    assert (
        lcm_url("udpm://239.255.76.67:7667?recv_buf_size=1000")
        == "udpm://239.255.76.67:7667?recv_buf_size=1000"
    )
    assert lcm_url("memq://") == "memq://"
