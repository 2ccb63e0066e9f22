"""Every error fara-drake raises on purpose, in one place.

- `InputError` (and its kinds `ScenarioError`, `ParameterError` with
  `ParameterRangeError`, `SweepError`, `UsageError`): bad input,
  found before any simulation starts; the message names the field, its value and the rule.
  The command line exits 2.
- `SimulationDiverged`: a closed loop left the admissible region; says when and which
  joint. The command line exits 1.
- `ControllerFailure`: a control law raised an exception that is not arithmetic (a bug,
  such as a typo in a user's controller); reported as such, never as a divergence or as
  bad input. The command line exits 3. `ControllerExit`, one kind of it: a controller
  that ended the process (`sys.exit` at import, in its factory or in its law; `os._exit` or
  a crash of the process that ran it, which `run` reports from its parent). Any other
  BaseException a controller raises (GeneratorExit, a library's own kind) is its bug too;
  only `INTERRUPTIONS` (Ctrl-C, `RunTimedOut`) pass through a controller as themselves.
"""

MAX_MESSAGE = 1000  # characters of a message; the rest is cut (a value can be huge)


def bounded(text: str, limit: int = MAX_MESSAGE) -> str:
    """`text` cut to `limit` characters, saying how many were left out."""
    if len(text) <= limit:
        return text
    return f"{text[:limit]}... ({len(text) - limit} more characters)"


class FaraDrakeError(Exception):
    """Base of the errors below; a message is at most MAX_MESSAGE characters long."""

    def __str__(self) -> str:
        return bounded(super().__str__())


class InputError(FaraDrakeError):
    """Bad input: the message names the field, its value and the rule it breaks."""


class ScenarioError(InputError):
    """A scenario field with a bad value."""


class ParameterError(InputError):
    """A controller parameter outside its admissible range, or unknown."""


class ParameterRangeError(ParameterError):
    """A controller parameter that breaks one of the paper's admissible ranges (or a
    relation between parameters) by itself, whatever the arm: the one refusal a sweep
    leaves to its points past an axis's first value, so it can probe where a range ends."""


class SweepError(InputError):
    """A bad sweep, study or tuning spec."""


class UsageError(InputError):
    """Bad input on the command line: one line on stderr, exit status 2."""


class SimulationDiverged(FaraDrakeError, RuntimeError):
    """A closed-loop run left the admissible region: says when and which joint."""

    def __init__(self, time: float, joint: int, reason: str):
        self.time = time
        self.joint = joint
        self.reason = reason
        super().__init__(f"simulation diverged at t = {time:.4f} s on joint {joint}: {reason}")

    def __reduce__(self):  # rebuilt from its fields in another process
        return type(self), (self.time, self.joint, self.reason)


class ControllerFailure(FaraDrakeError, RuntimeError):
    """A control law raised an unexpected exception: a bug in that controller."""

    def __init__(self, controller: str, time: float, error: BaseException | str):
        self.controller = controller
        self.time = time
        self.detail = error if isinstance(error, str) else f"{type(error).__name__}: {error}"
        super().__init__(
            f"controller {controller} failed at t = {time:.4f} s with "
            f"{self.detail} (a bug in the control law, not a divergence)"
        )

    def __reduce__(self):
        return type(self), (self.controller, self.time, self.detail)


class JointLeftRange(SimulationDiverged):
    """A joint left its position range by more than the scenario's margin (a
    SimulationDiverged, exit 1): `joint 1 left its range [-2.90, 2.90] at t = 0.83 s
    (q = -3.4)`."""

    def __init__(self, time: float, joint: int, lower: float, upper: float, q: float):
        self.lower, self.upper, self.q = lower, upper, q
        reason = f"left its range [{lower:.2f}, {upper:.2f}] (q = {q:.3g})"
        super().__init__(time, joint, reason)
        self.args = (
            f"joint {joint} left its range [{lower:.2f}, {upper:.2f}] at "
            f"t = {time:.3g} s (q = {q:.3g})",
        )

    def __reduce__(self):
        return type(self), (self.time, self.joint, self.lower, self.upper, self.q)


class ControllerExit(ControllerFailure):
    """A controller ended its process instead of returning (`how`: "called sys.exit(0)",
    "killed its process with SIGSEGV", ...) while `stage` ("its module was imported",
    "its factory ran", "its law ran at t = 0.0020 s")."""

    def __init__(self, controller: str, how: str, stage: str):
        self.how, self.stage = how, stage
        RuntimeError.__init__(
            self,
            f"controller {controller} {how} while {stage}; a "
            f"controller must return a System and torques, never "
            f"end the process (a bug in the controller)",
        )
        self.controller, self.time, self.detail = controller, 0.0, how

    def __reduce__(self):
        return type(self), (self.controller, self.how, self.stage)


class TrialFailed(FaraDrakeError):
    """A tuning or calibration trial that ran but cannot be scored (a torque past the
    limit, a metric that cannot form a ratio to its target): neither bad input nor a bug.
    `optimize.trials.evaluated` records it as the trial's failure and the study goes on;
    it never reaches the command line."""


class RunTimedOut(BaseException):
    """A run, a sweep point or a trial went past its wall-clock limit (runtime.deadline).
    A BaseException, as KeyboardInterrupt is: an interruption from outside, which a
    controller's `except Exception` must not swallow. The command line exits 1."""

    def __init__(self, what: str, seconds: float, where: str = ""):
        self.what, self.seconds, self.where = what, seconds, where
        super().__init__(
            f"{what} timed out after {seconds:g} s of wall-clock time"
            + (f" ({where})" if where else "")
            + "; a hanging controller or a run far slower than its estimate: "
            "--timeout SECONDS sets the limit"
        )

    def __reduce__(self):
        return type(self), (self.what, self.seconds, self.where)


# What a controller's code may raise that is not its bug: interruptions from outside the
# controller (Ctrl-C, a wall-clock limit). Every other BaseException raised by its module,
# factory or law (an Exception, GeneratorExit, a library's own `class Cancelled(BaseException)`)
# is its bug, caught as `except BaseException` after `except INTERRUPTIONS: raise`; SystemExit
# is caught before either, as ControllerExit (the controller tried to end the process).
INTERRUPTIONS = (KeyboardInterrupt, RunTimedOut)
