"""The status-driven loop of `fara-drake serve` (fara_drake/hardware/serve.py explains the
timing): wait for a status, advance the controller to the time of its answer, publish."""

from __future__ import annotations

import math
import time

import numpy as np
from pydrake.systems.analysis import Simulator

from ..config.scenario import Scenario
from .link import LinkError, LinkSpec, stamp
from .serve import DEFAULT_STALE_PERIODS, DEFAULT_WAIT, ControllerParts, StatusInbox


class ControllerLoop:
    """One session of `parts` (build_controller_side's) on `link`; `run()` returns a
    ServeSession (fara_drake/hardware/serve_record.py)."""

    def __init__(
        self,
        parts: ControllerParts,
        scenario: Scenario,
        link: LinkSpec,
        stale_periods: int = DEFAULT_STALE_PERIODS,
        wait: float = DEFAULT_WAIT,
    ):
        self.parts, self.scenario, self.link = parts, scenario, link
        n, self.period = scenario.num_joints, scenario.control_period
        self.steps = int(round(scenario.duration / self.period))
        self.stale_after, self.wait = stale_periods * self.period, wait
        self.simulator = Simulator(parts.diagram)
        self.context = self.simulator.get_mutable_context()
        self._publish_context = parts.publisher.GetMyContextFromRoot(self.context)
        self._ports = {
            name: parts.diagram.GetInputPort(name)
            for name in ("state", "command_time", "applied_torque")
            if parts.diagram.HasInputPort(name)
        }
        self.inbox = StatusInbox(n, link.status_channel)
        parts.lcm.Subscribe(link.status_channel, self.inbox)
        size = self.steps + 2
        self.recv, self.done, self.compute = (np.full(size, np.nan) for _ in range(3))
        self.q, self.v, self.tau = (np.full((size, n), np.nan) for _ in range(3))
        self.last_k, self.last_wall, self.stop = -1, math.nan, None
        self.skipped = 0
        self._warm_up()

    def _warm_up(self, periods: int = 20) -> None:
        """Runs the controller for a few periods at q0 on a context of its own, before any
        status: the first steps of a process are slow (allocations, caches), and they
        would otherwise be the session's first answers. Nothing is published (the
        publisher publishes only when forced) and the session's context is untouched, as
        with the preflight's first-sample check of `run`."""
        context = self.parts.diagram.CreateDefaultContext()
        x0 = np.r_[self.scenario.q0, self.scenario.v0]
        self._ports["state"].FixValue(context, x0)
        self._ports["command_time"].FixValue(context, [0.0])
        if "applied_torque" in self._ports:
            self._ports["applied_torque"].FixValue(context, np.zeros(len(self.scenario.q0)))
        Simulator(self.parts.diagram, context).AdvanceTo(periods * self.period)
        self.parts.diagram.GetOutputPort("torque").Eval(context)

    def run(self):
        """Serves until the status at the scenario's end is answered, or the status is
        stale; on any exception (a controller's failure, Ctrl-C) sends zero torque first."""
        from .serve_record import serve_session

        try:
            batch = self._wait_first()
            self.answer(batch[0], first=True, publish=len(batch) == 1)
            batch = batch[1:]
            while True:
                for status in batch:
                    self.answer(status, publish=status is batch[-1])
                if self.last_k >= self.steps:
                    break
                batch = self._next()
                if not batch:
                    break
        except BaseException:
            self.send_zero()
            raise
        return serve_session(self)

    def _receive(self):
        self.parts.lcm.HandleSubscriptions(1)
        if self.inbox.bad is not None:
            raise self.inbox.bad

    def _wait_first(self) -> list:
        deadline = time.monotonic() + self.wait
        while not self.inbox.queue:
            if time.monotonic() > deadline:
                raise LinkError(
                    f"no status on {self.link.status_channel} at {self.link.url} "
                    f"within {self.wait:g} s (is the arm or `fara-drake plant` "
                    f"running with the same --lcm and channels?)"
                )
            self._receive()
        return self._fresh(self.inbox.take(), -1)

    def _fresh(self, statuses: list, after: int) -> list:
        """The statuses of samples after `after` and within the session, once each (the
        arm repeats its status while it waits or holds). The arm's last status, of
        t_N+1, also ends the session when the one of t_N was lost."""
        fresh, last = [], after
        for status in statuses:
            k = round(status[1] * 1e-6 / self.period)
            if last < k <= self.steps + 1:
                fresh.append(status)
                last = k
        return fresh

    def _next(self) -> list:
        """The statuses not answered yet, oldest first; [] (and `stop` said) when the
        status is stale."""
        while True:
            batch = self._fresh(self.inbox.take(), self.last_k)
            if batch:
                return batch
            if time.monotonic() - self.last_wall > self.stale_after:
                t = self.last_k * self.period
                self.stop = (
                    f"stale status: no new status on {self.link.status_channel} for "
                    f"{self.stale_after:g} s after the one of t = {t:.3f} s; sent "
                    f"zero torque and stopped"
                )
                self.send_zero()
                return []
            self._receive()

    def answer(self, status, first: bool = False, publish: bool = True) -> None:
        """Advances the controller to the time of the answer to `status` and records it;
        publishes the answer unless `publish` is False (a newer status is waiting)."""
        wall, utime, q, v, measured = status
        t = utime * 1e-6
        k = round(t / self.period)
        self._ports["state"].FixValue(self.context, np.r_[q, v])
        if "applied_torque" in self._ports:
            self._ports["applied_torque"].FixValue(self.context, np.asarray(measured))
        start = time.monotonic()
        if first:
            self.context.SetTime(t)
            self.simulator.Initialize()
            self.tau[k] = self._advance(t, publish)
        tau = self._advance(t + self.period, publish)
        self.skipped += not publish
        self.done[k] = time.monotonic()
        self.compute[k] = self.done[k] - start
        if k + 1 < len(self.tau):
            self.tau[k + 1] = tau
        self.recv[k], self.q[k], self.v[k] = wall, q, v
        self.last_k, self.last_wall = k, wall

    def _advance(self, t: float, publish: bool) -> np.ndarray:
        """Advances just past t (so that the controller's update at t is done) and
        publishes its torque, stamped t, if `publish`."""
        self.simulator.AdvanceTo(t + 1e-6 * self.period)
        if publish:
            self._ports["command_time"].FixValue(self.context, [t])
            self.parts.publisher.ForcedPublish(self._publish_context)
        return self.parts.diagram.GetOutputPort("torque").Eval(self.context).copy()

    def send_zero(self) -> None:
        """One zero-torque command, stamped for the next period (torque-only message)."""
        from drake import lcmt_iiwa_command

        message = lcmt_iiwa_command()
        message.utime = stamp(max(self.last_k + 2, 0) * self.period)
        message.num_joints, message.joint_position = 0, []
        message.num_torques = self.scenario.num_joints
        message.joint_torque = [0.0] * self.scenario.num_joints
        self.parts.lcm.Publish(self.link.command_channel, message.encode())
