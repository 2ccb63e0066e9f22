"""The protocol of `plant` and `serve` without the clock (fara_drake/hardware/lockstep.py):
both sides' code, Drake's driver systems and the LCM messages, in one process, in turn.

These tests do not depend on the machine's load: a difference from the in-process run is
a difference in what the two sides compute (docs/hardware.md, "Stamps" and "Lost
statuses")."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from fara_drake.config.scenario import PAPER_CASES
from fara_drake.hardware.link import LinkError, LinkSpec, sample_index
from fara_drake.hardware.lockstep import lockstep
from fara_drake.hardware.replay import replay
from fara_drake.hardware.serve import build_controller_side
from fara_drake.hardware.serve_loop import ControllerLoop, hermite
from fara_drake.hardware.serve_record import serve_session
from fara_drake.sim.metrics import compute
from fara_drake.sim.simulation import simulate

SESSION = 2.0  # s: the RMSE window is [1.5, 2] s
CASE = PAPER_CASES["sinusoidal"].replace(duration=SESSION)


def delayed_run(method):
    return simulate(CASE.replace(sensors=replace(CASE.sensors, delay=1)), method)


@pytest.mark.parametrize(
    "method, messages", [("A4", "iiwa"), ("A5", "iiwa"), ("A5R", "iiwa"), ("A5R", "panda")]
)
def test_a_session_in_turn_is_the_in_process_run_with_one_period_of_delay(method, messages):
    """Every command in time: the arm's trajectory is the in-process run with
    sensors.delay = 1 bit for bit. Before the stamps were read as samples (link.
    sample_index), 24 of 3001 statuses came stamped 1 us early, the controller's update
    of the next sample ran one answer late, and A5R's adaptive estimator took the glitch
    for noise: 3.2-3.8x the in-process RMSE, as the two-process sessions had shown."""
    arm, session = lockstep(CASE, method, messages=messages)
    reference = delayed_run(method)
    assert arm.age.max() == 0 and arm.age.min() == 0
    assert np.array_equal(arm.trajectory.q, reference.q)
    # the controller's commands (the arm's own tau is clamped to the effort limits)
    assert np.array_equal(session.trajectory.tau, reference.tau)
    assert compute(arm.trajectory).rmse == compute(reference).rmse
    assert session.timing["lost_statuses"] == 0 and session.timing["repeated_statuses"] == 0


def test_drakes_status_sender_stamps_some_samples_a_microsecond_early():
    """The premise of sample_index: IiwaStatusSender stamps with its context's time (its
    `time_measured` input unset, as the arm leaves it) truncated to whole microseconds, and
    1025 * 0.001 is 1.0249999999999999 in floating point: the stamp is 1024999 us."""
    from drake import lcmt_iiwa_status
    from pydrake.lcm import DrakeLcm
    from pydrake.manipulation import IiwaStatusSender
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.lcm import LcmPublisherSystem

    lcm, heard = DrakeLcm("memq://"), []
    builder = DiagramBuilder()
    sender = builder.AddSystem(IiwaStatusSender(1))
    publisher = builder.AddSystem(
        LcmPublisherSystem.Make(
            "S", lcmt_iiwa_status, lcm, publish_period=0.0, use_cpp_serializer=True
        )
    )
    builder.Connect(sender.get_output_port(), publisher.get_input_port())
    for i in range(sender.num_input_ports()):
        if sender.get_input_port(i).get_name() != "time_measured":  # unset: the context's
            builder.ExportInput(sender.get_input_port(i))
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    for i in range(diagram.num_input_ports()):
        diagram.get_input_port(i).FixValue(context, [0.0])
    lcm.Subscribe("S", lambda data: heard.append(lcmt_iiwa_status.decode(data).utime))
    for k in (1024, 1025, 1026):
        context.SetTime(k * 0.001)
        diagram.ForcedPublish(context)
    lcm.HandleSubscriptions(0)
    assert heard == [1024000, 1024999, 1026000]
    assert [sample_index(u, 0.001) for u in heard] == [1024, 1025, 1026]


LOST = list(range(37, 2000, 97))  # 21 of 2001 statuses (1 %), spread over the session


def test_lost_statuses_interpolated_leave_a5r_on_the_loop_it_ran():
    """21 statuses never reach the controller; the arm holds the previous command at
    each (age 1), which the replay models. With the lost samples filled by interpolation
    the session is the replay to 0.1 % on every joint. Repeating the next status (the
    loop's old behaviour) gives a glitch that A5R's adaptive estimator reads as noise:
    measured 3.5x on joint 1."""
    arm, session = lockstep(CASE, "A5R", lost=LOST)
    assert int(np.sum(arm.age >= 1)) == len(LOST)
    reference = np.array(compute(replay(CASE, "A5R", arm.age)).rmse)
    filled = np.array(compute(arm.trajectory).rmse)
    assert np.allclose(filled, reference, rtol=1e-3), filled / reference
    timing = session.timing
    assert (timing["lost_statuses"], timing["lost_gaps"]) == (len(LOST), len(LOST))
    assert timing["longest_gap_periods"] == 1 and timing["lost_policy"] == "interpolate"
    arm, _ = lockstep(CASE, "A5R", lost=LOST, lost_policy="repeat")
    repeated = np.array(compute(arm.trajectory).rmse)
    assert np.max(repeated / reference) > 2.0, repeated / reference


def test_hermite_fill_by_hand():
    """q = t^3 between t = 0 (q 0, qdot 0) and t = 2 (q 8, qdot 12), T = 1: at t = 1,
    s = 1/2, h = 2: q = (3/4 - 1/4) 8 + (1/8 - 1/4) 2 12 = 1 and
    qdot = (3/2 - 3) / 2 (0 - 8) + (3/4 - 1) 12 = 3, the cubic's own values."""
    assert hermite(0, [0.0], [0.0], 2, [8.0], [12.0], 1, 1.0) == pytest.approx([1.0, 3.0])
    # a quarter of the way on a gap of 4 periods of 0.5 s: t = 0.5, q 0.125, qdot 0.75
    assert hermite(3, [0.0], [0.0], 7, [8.0], [12.0], 4, 0.5) == pytest.approx([0.125, 0.75])


def fed_loop(stamps):
    """A ControllerLoop on memq:// fed statuses with the given stamps (us), as the
    inbox queues them, through its own selection and answer."""
    scenario = PAPER_CASES["sinusoidal"].replace(duration=2.0)
    link = LinkSpec("memq://")
    loop = ControllerLoop(build_controller_side(scenario, "A4", None, link), scenario, link)
    n = scenario.num_joints
    statuses = [
        (1e-3 * i, u, list(scenario.q0), [0.0] * n, [0.0] * n) for i, u in enumerate(stamps)
    ]
    first = loop._fresh(statuses[:1], -1)
    loop.answer(first[0], first=True)
    for status in loop._fresh(statuses[1:], loop.last_k):
        loop.answer(status)
    return serve_session(loop).timing


def test_lost_and_repeated_statuses_are_counted_from_the_stamps():
    """Stamps 0, 0 (the arm waiting: not counted), 1, 2, 2 (repeated), 5 (3 and 4 lost),
    4 (out of order: repeated), 6, 9 (7 and 8 lost; 8 stamped 1 us early does not
    matter), 9, 9 (the arm holding its last: not counted) ms."""
    timing = fed_loop([0, 0, 1000, 2000, 2000, 5000, 4000, 6000, 8999, 8999, 8999])
    assert timing["lost_statuses"] == 4 and timing["lost_gaps"] == 2
    assert timing["longest_gap_periods"] == 2 and timing["repeated_statuses"] == 2


def test_a_status_of_the_other_message_set_is_refused():
    from drake import lcmt_iiwa_status

    scenario = PAPER_CASES["sinusoidal"].replace(duration=2.0)
    link = LinkSpec("memq://", messages="panda")
    assert (link.status_channel, link.command_channel) == ("PANDA_STATUS", "PANDA_COMMAND")
    parts = build_controller_side(scenario, "A4", None, link)
    loop = ControllerLoop(parts, scenario, link, wait=1.0)
    parts.lcm.Publish("PANDA_STATUS", lcmt_iiwa_status().encode())
    with pytest.raises(LinkError, match="a status on PANDA_STATUS: not a lcmt_panda_status"):
        loop.run()


def test_an_unknown_message_set_is_refused():
    with pytest.raises(LinkError, match="--messages 'kuka': must be one of iiwa, panda"):
        LinkSpec("memq://", messages="kuka")
