"""The status-driven loop of `fara-drake serve` (fara_drake/hardware/serve.py explains the
timing): wait for a status, advance the controller to the time of its answer, publish.

A status that never arrives (lost: the stamps jump by more than one period) leaves the
controller's updates between the last status answered, of t_a, and the next, of t_b,
without a measurement of their own. `lost_policy` says what they sample:
- "interpolate" (the default): the cubic Hermite interpolant of the positions and
  velocities of t_a and t_b (`hermite`). Both are known when the loop runs those updates,
  because it runs them late, on the arrival of t_b. Their commands are not sent (they are
  past); only the controller's memory sees the filled samples.
- "hold": the last status received, of t_a (a sample-and-hold);
- "repeat": the status of t_b (what the loop did before the policy existed).
A controller whose memory differentiates the measurement sees a held or repeated sample as
a jump: A5R's adaptive estimator reads it as noise (docs/hardware.md, "Lost statuses").
"""

from __future__ import annotations

import math
import time

import numpy as np
from pydrake.systems.analysis import Simulator

from ..config.scenario import Scenario
from ..errors import InputError
from .link import LinkError, LinkSpec, sample_index, stamp
from .serve import DEFAULT_STALE_PERIODS, DEFAULT_WAIT, ControllerParts, StatusInbox

LOST_POLICIES = ("interpolate", "hold", "repeat")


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
        lost_policy: str = "interpolate",
    ):
        if lost_policy not in LOST_POLICIES:
            raise InputError(
                f"--lost-status {lost_policy!r}: must be one of {', '.join(LOST_POLICIES)}"
            )
        self.parts, self.scenario, self.link = parts, scenario, link
        self.lost_policy = lost_policy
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
        self.inbox = StatusInbox(n, link.status_channel, link.message_set)
        parts.lcm.Subscribe(link.status_channel, self.inbox)
        size = self.steps + 2
        self.recv, self.done, self.compute = (np.full(size, np.nan) for _ in range(3))
        self.q, self.v, self.tau = (np.full((size, n), np.nan) for _ in range(3))
        self.last_k, self.last_wall, self.stop = -1, math.nan, None
        self.skipped = self.repeated = self._pending = 0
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
        if "command_time" in self._ports:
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
        """The statuses of samples after `after` and within the session, once each. A
        status whose sample is not after the last one taken is `repeated` (sent twice, or
        out of order) when a newer status follows it: the arm itself repeats its status
        of t_0 while it waits and its last one while it holds after its end or a stop,
        and those are not counted. The arm's last status, of t_N+1, also ends the
        session when the one of t_N was lost."""
        fresh, last = [], after
        for status in statuses:
            k = sample_index(status[1], self.period)
            if last < k <= self.steps + 1:
                fresh.append(status)
                last = k
                self.repeated, self._pending = self.repeated + self._pending, 0
            elif k == last and k > 0:
                self._pending += 1
            elif 0 < k < last:
                self.repeated += 1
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
        k = sample_index(utime, self.period)
        t = k * self.period  # the sample's time as the controller's Simulator computes it
        start = time.monotonic()
        if not first and k > self.last_k + 1:
            self._through_lost(k, q, v)
        self._ports["state"].FixValue(self.context, np.r_[q, v])
        if "applied_torque" in self._ports:
            self._ports["applied_torque"].FixValue(self.context, np.asarray(measured))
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

    def _through_lost(self, k: int, q, v) -> None:
        """The controller's updates for the statuses lost between the last one answered and
        the one of t_k, q and v (`lost_policy`, module docstring). A measured torque
        (`applied_torque`) stays the last one received."""
        a = self.last_k
        if self.lost_policy == "repeat":
            return
        for m in range(a + 1, k):
            if self.lost_policy == "hold":
                x = np.r_[self.q[a], self.v[a]]
            else:
                x = hermite(a, self.q[a], self.v[a], k, q, v, m, self.period)
            self._ports["state"].FixValue(self.context, x)
            self.simulator.AdvanceTo((m + 1) * self.period + 1e-6 * self.period)

    def _advance(self, t: float, publish: bool) -> np.ndarray:
        """Advances just past t (so that the controller's update at t is done) and
        publishes its torque, stamped t, if `publish`."""
        self.simulator.AdvanceTo(t + 1e-6 * self.period)
        if publish:
            if "command_time" in self._ports:
                self._ports["command_time"].FixValue(self.context, [t])
            self.parts.publisher.ForcedPublish(self._publish_context)
        return self.parts.diagram.GetOutputPort("torque").Eval(self.context).copy()

    def send_zero(self) -> None:
        """One zero-torque command, stamped for the next period (torque-only message)."""
        utime = stamp(max(self.last_k + 2, 0) * self.period)
        message = self.link.message_set.zero_command(self.scenario.num_joints, utime)
        self.parts.lcm.Publish(self.link.command_channel, message.encode())


def hermite(a: int, qa, va, b: int, qb, vb, m: int, period: float) -> np.ndarray:
    """[q; qdot] at sample m between samples a < m < b: the cubic Hermite interpolant of
    the positions and velocities measured at a and b. With s = (m - a) / (b - a) and
    h = (b - a) T:
        q = (2s^3 - 3s^2 + 1) qa + (s^3 - 2s^2 + s) h va + (3s^2 - 2s^3) qb + (s^3 - s^2) h vb,
    and qdot its derivative in time. Exact for a cubic motion; its error, of order
    h^4 q^(4) / 384, lies far below the third difference j^3 q^(3) of a smooth motion that
    A5R's noise estimate reads (docs/hardware.md, "Lost statuses")."""
    h, s = (b - a) * period, (m - a) / (b - a)
    qa, va, qb, vb = (np.asarray(x, dtype=float) for x in (qa, va, qb, vb))
    q = (
        (2 * s**3 - 3 * s**2 + 1) * qa
        + (s**3 - 2 * s**2 + s) * h * va
        + (3 * s**2 - 2 * s**3) * qb
        + (s**3 - s**2) * h * vb
    )
    v = (6 * s**2 - 6 * s) / h * (qa - qb) + (3 * s**2 - 4 * s + 1) * va + (3 * s**2 - 2 * s) * vb
    return np.r_[q, v]
