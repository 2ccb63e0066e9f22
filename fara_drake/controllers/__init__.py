"""The paper's methods A1-A5, the CTC baseline, and controllers users bring, by name.

A controller name is one of:
- a built-in method: A1-A5, CTC;
- a name an installed package registers in the entry-point group `fara_drake.controllers`;
- `module.path:factory`, any importable factory, or `path/to/file.py:factory`.

A user's factory is called with the keyword arguments `num_joints`, `period` (the control
period, s) and `nominal` (a `NominalModel` of the arm scaled by the scenario's model-error
factor; a model-free controller ignores it), plus `params` if the factory has a `params`
attribute naming its parameter dataclass (a `ControllerParams` subclass, whose defaults and
rules then serve `[params.NAME]` tables, `--param` and tuning like a built-in's). It
returns a Drake System with input ports `state` ([q; qdot]) and `reference`
([q_d; qdot_d; qddot_d]) and output port `torque`; a `sliding_surface` port is optional.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import sys
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from importlib import metadata
from pathlib import Path

from ..errors import INTERRUPTIONS, ControllerExit, ControllerFailure, InputError, ParameterError
from ..plant.nominal import NominalModel
from .a1_smc import A1Controller, A1Params
from .a2_finite_time import A2Controller, A2Params
from .a3_approx_fixed_time import A3Controller, A3Params
from .a4_global_fixed_time import A4Controller, A4Params
from .a5_mf_nfxtsmc import A5Controller, A5Params
from .a5r_robust import A5RController, A5RParams
from .ctc import CTCParams, make_ctc
from .params import ControllerParams

ENTRY_POINT_GROUP = "fara_drake.controllers"


@dataclass(frozen=True)
class Method:
    """A named controller. `build(*, params, num_joints, period, nominal, scenario)` returns
    the System; `nominal` is None for a method that is not `model_based`. `code_digest`:
    a user's controller's code identity (`code_digest`); empty for the built-ins."""

    name: str
    title: str
    params: type | None
    build: Callable
    model_based: bool = True
    code_digest: str = ""


def _model_based(cls):
    return lambda *, params, nominal, period, **_: cls(params, nominal, period)


METHODS = {
    m.name: m
    for m in (
        Method("A1", "Conventional SMC", A1Params, _model_based(A1Controller)),
        Method("A2", "Finite-time SMC", A2Params, _model_based(A2Controller)),
        Method("A3", "Approximate fixed-time SMC", A3Params, _model_based(A3Controller)),
        Method("A4", "Global fixed-time NTSMC", A4Params, _model_based(A4Controller)),
        Method(
            "A5",
            "Proposed MF-NFxTSMC",
            A5Params,
            lambda *, params, num_joints, period, **_: A5Controller(params, num_joints, period),
            model_based=False,
        ),
        Method(
            "A5R",
            "A5 robust to real actuators and sensors",
            A5RParams,
            lambda *, params, num_joints, period, scenario, **_: A5RController(
                params,
                num_joints,
                period,
                scenario.perturbations.torque_limit,
                scenario.sensors.delay,
            ),
            model_based=False,
        ),
        Method(
            "CTC",
            "Computed torque on the nominal model (baseline)",
            CTCParams,
            lambda *, params, nominal, period, **_: make_ctc(params, nominal, period),
        ),
    )
}
PAPER_METHODS = ("A1", "A2", "A3", "A4", "A5")


def get_method(name: str) -> Method:
    """The method called `name`: built-in, registered by an installed package, or
    `module.path:factory`. Raises InputError naming the controller."""
    if not isinstance(name, str) or not name:
        raise InputError(f"controller = {name!r}: expected a method name or module.path:factory")
    if name in METHODS:
        return METHODS[name]
    return _plugin(name)


def code_digest(name: str) -> str:
    """The identity of method `name`'s code, so a sweep point or a tuning study made with
    one version of a user's controller is never resumed with another: a digest of the
    bytes of the file its factory was loaded from (`file.py:factory`; for
    `package.module:factory` and an entry point, that module's source file, if it has
    one). Empty for the built-in methods, which are this package's code. Only that one
    file is hashed: a module it imports is not."""
    return get_method(name).code_digest


def _source_digest(module) -> str:
    """The digest of `module`'s source file; empty for a module without one (a compiled
    or namespace module)."""
    file = getattr(module, "__file__", None)
    if not (isinstance(file, str) and file.endswith(".py") and Path(file).is_file()):
        return ""
    return hashlib.sha256(Path(file).read_bytes()).hexdigest()[:16]


@cache
def _plugin(name: str) -> Method:
    factory, module = _entry_point(name) if ":" not in name else _import_factory(name)
    if not callable(factory):
        raise InputError(f"controller = {name!r}: {factory!r} is not callable")
    params = getattr(factory, "params", None)
    if params is not None and not (
        isinstance(params, type) and issubclass(params, ControllerParams)
    ):
        raise InputError(
            f"controller = {name!r}: its `params` attribute must be a "
            f"ControllerParams subclass, not {params!r}"
        )
    title = (factory.__doc__ or name).strip().splitlines()[0]
    build = _plugin_build(name, factory, params is not None)
    return Method(name, title, params, build, code_digest=_source_digest(module))


def _entry_point(name: str):
    found = [ep for ep in metadata.entry_points(group=ENTRY_POINT_GROUP) if ep.name == name]
    if not found:
        raise InputError(
            f"controller = {name!r}: must be one of {', '.join(available())} "
            f"or module.path:factory"
        )
    try:
        factory = found[0].load()
        return factory, sys.modules.get(found[0].module)
    except SystemExit as err:
        raise ControllerExit(name, exit_call(err), "its module was imported") from None
    except Exception as err:  # a broken plugin package: say which
        raise InputError(
            f"controller = {name!r}: its entry point {found[0].value!r} failed to "
            f"load ({type(err).__name__}: {err})"
        ) from None


def _import_factory(name: str):
    module_name, _, attribute = name.rpartition(":")
    try:
        module = (
            _load_file(module_name)
            if module_name.endswith(".py")
            else importlib.import_module(module_name)
        )
    except ImportError as err:
        raise InputError(f"controller = {name!r}: cannot import {module_name!r} ({err})") from None
    except SystemExit as err:
        raise ControllerExit(name, exit_call(err), "its module was imported") from None
    except INTERRUPTIONS:
        raise
    except BaseException as err:  # the user's module failed while loading: say so, briefly
        raise InputError(
            f"controller = {name!r}: cannot load {module_name!r} ({type(err).__name__}: {err})"
        ) from None
    try:
        factory = module
        for part in attribute.split("."):
            factory = getattr(factory, part)
    except AttributeError:
        raise InputError(f"controller = {name!r}: {module_name!r} has no {attribute!r}") from None
    return factory, module


def _load_file(path: str):
    """A module from a file path (relative to the working folder)."""
    file = Path(path).resolve()
    if not file.is_file():
        raise ImportError(f"no such file {str(file)!r}")
    spec = importlib.util.spec_from_file_location(f"fara_drake_user_{file.stem}", file)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses and pickling look modules up by name
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[spec.name]
        raise
    return module


def _plugin_build(name, factory, takes_params):
    def build(*, params, num_joints, period, nominal, **_):
        kwargs = {"num_joints": num_joints, "period": period, "nominal": nominal}
        if takes_params:
            kwargs["params"] = params
        try:
            return factory(**kwargs)
        except InputError:
            raise
        except SystemExit as err:
            raise ControllerExit(name, exit_call(err), "its factory ran") from None
        except INTERRUPTIONS:
            raise
        except BaseException as err:  # the user's factory failed: its bug, said as such
            raise ControllerFailure(name, 0.0, err) from None

    return build


def exit_call(err: SystemExit) -> str:
    """`called sys.exit(CODE)`, for a controller that raised SystemExit."""
    return f"called sys.exit({err.code!r})"


def available() -> list[str]:
    """The built-in names, then those installed packages register."""
    names = list(METHODS)
    names += sorted(
        ep.name for ep in metadata.entry_points(group=ENTRY_POINT_GROUP) if ep.name not in METHODS
    )
    return names


def make_controller(name: str, params: ControllerParams | None = None, *, scenario):
    """The controller System for `scenario`; model-based methods get a nominal model scaled
    by `scenario.model_uncertainty` (paper: 0.9). Checks the ports a user's System has."""
    method = get_method(name)
    if method.params is not None:
        params = params if params is not None else method.params()
        if not isinstance(params, method.params):
            raise ParameterError(
                f"{name} needs {method.params.__name__}, not {type(params).__name__}"
            )
    n = scenario.num_joints
    nominal = (
        NominalModel(scenario.arm, scenario.model_uncertainty) if method.model_based else None
    )
    system = method.build(
        params=params,
        num_joints=n,
        period=scenario.control_period,
        nominal=nominal,
        scenario=scenario,
    )
    check_ports(name, system, n)
    return system


def check_ports(name: str, system, n: int) -> None:
    """A controller's ports: `torque` out (n), `state` (2n) and `reference` (3n) in."""
    from pydrake.systems.framework import System

    if not isinstance(system, System):
        raise InputError(
            f"controller = {name!r}: the factory returned {type(system).__name__}, "
            f"not a Drake System"
        )
    expected = (("output", "torque", n), ("input", "state", 2 * n), ("input", "reference", 3 * n))
    for kind, port, size in expected:
        has = system.HasOutputPort(port) if kind == "output" else system.HasInputPort(port)
        if not has:
            raise InputError(
                f"controller = {name!r}: needs an {kind} port {port!r} of size {size}"
            )
        found = (
            system.GetOutputPort(port) if kind == "output" else system.GetInputPort(port)
        ).size()
        if found != size:
            raise InputError(
                f"controller = {name!r}: {kind} port {port!r} has size {found}; "
                f"the arm has {n} joints, so it must be {size}"
            )


__all__ = [
    "METHODS",
    "PAPER_METHODS",
    "ControllerParams",
    "ParameterError",
    "Method",
    "available",
    "code_digest",
    "get_method",
    "make_controller",
    "check_ports",
]
