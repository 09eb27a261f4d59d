"""Helpers shared by the pythonfmu slaves: typed variable registration with units, guarded calls.

pythonfmu turns an uncaught Python exception into fmi2Fatal and discards the instance, so every
entry point of a slave goes through :func:`guarded`, which logs the error (naming the function)
and returns ``False`` (``do_step`` then reports fmi2Discard).  pythonfmu's ``Real`` cannot carry
units; :func:`add_real` records them in ``slave.fmi_units`` and the builder writes them into the
modelDescription.
"""

from __future__ import annotations

import math
import traceback

from pythonfmu import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Status

#: Units used by the FMUs: name -> (SI base-unit exponents, [(display unit, factor)]).
UNITS = {
    "rad": ({"rad": 1}, [("deg", 180.0 / math.pi)]),
    "rad/s": ({"rad": 1, "s": -1}, [("deg/s", 180.0 / math.pi), ("rpm", 30.0 / math.pi)]),
    "m/s": ({"m": 1, "s": -1}, [("kn", 3600.0 / 1852.0), ("km/h", 3.6)]),
    "m": ({"m": 1}, []),
    "m2": ({"m": 2}, []),
    "s": ({"s": 1}, [("ms", 1000.0)]),
    "N": ({"kg": 1, "m": 1, "s": -2}, [("kN", 1e-3)]),
    "N.m": ({"kg": 1, "m": 2, "s": -2}, [("kN.m", 1e-3)]),
    "N/rad": ({"kg": 1, "m": 1, "s": -2, "rad": -1}, [("N/deg", math.pi / 180.0)]),
    "N.m/rad": ({"kg": 1, "m": 2, "s": -2, "rad": -1}, []),
    "N.m.s/rad": ({"kg": 1, "m": 2, "s": -1, "rad": -1}, []),
    "kg": ({"kg": 1}, []),
    "kg.m2": ({"kg": 1, "m": 2}, []),
    "kg/m3": ({"kg": 1, "m": -3}, []),
    "m/s2": ({"m": 1, "s": -2}, []),
    "1/rad": ({"rad": -1}, []),
    "1/rad2": ({"rad": -2}, []),
    "1": ({}, []),
}

#: Mapping of the unit strings in parameter dataclass metadata to FMI unit names.
UNIT_ALIASES = {"-": "1", "N m/rad": "N.m/rad", "N m s/rad": "N.m.s/rad", "kg m^2": "kg.m2",
                "kg/m^3": "kg/m3", "m/s^2": "m/s2", "1/rad^2": "1/rad2", "m^2": "m2",
                "N m": "N.m"}


def fmi_unit(unit: str) -> str:
    """FMI unit name for a unit string of the parameter metadata."""
    u = UNIT_ALIASES.get(unit, unit)
    if u not in UNITS:
        raise KeyError(f"unit {unit!r} has no FMI unit definition")
    return u


def _attributes(causality, description, variability, initial) -> dict:
    kw = {"causality": causality, "description": description}
    if variability is not None:
        kw["variability"] = variability
    if initial is not None:
        kw["initial"] = initial
    return kw


def add_real(slave, name: str, *, causality, description: str, unit: str = "1",
             display_unit: str | None = None, variability=None, initial=None, getter=None,
             setter=None, start=None):
    """Register a Real variable and record its unit for the modelDescription."""
    if not hasattr(slave, "fmi_units"):
        slave.fmi_units = {}
    var = Real(name, getter=getter, setter=setter,
               **_attributes(causality, description, variability, initial))
    if start is not None:
        var.start = start
    slave.register_variable(var, nested=False)
    slave.fmi_units[name] = (fmi_unit(unit), display_unit)
    return var


def add_attribute_real(slave, name: str, **kw):
    """:func:`add_real` of a settable Real kept in ``slave.<name>`` (finite values only)."""
    return add_real(slave, name, getter=getter(slave, name),
                    setter=finite_setter(slave, name, store(slave, name)), **kw)


def add_integer(slave, name: str, *, causality, description: str, variability=None,
                initial=None, getter=None, setter=None):
    slave.register_variable(Integer(name, getter=getter, setter=setter,
                                    **_attributes(causality, description, variability, initial)),
                            nested=False)


def add_boolean(slave, name: str, *, causality, description: str, variability=None,
                initial=None, getter=None, setter=None):
    slave.register_variable(Boolean(name, getter=getter, setter=setter,
                                    **_attributes(causality, description, variability, initial)),
                            nested=False)


def finite_setter(slave, name: str, store):
    """Setter that accepts only finite numbers; otherwise logs an error and flags the instance.

    ``store(value)`` keeps an accepted value.  A rejected value leaves the old one in place and
    makes the next ``do_step`` return fmi2Discard (pythonfmu cannot return fmi2Error from
    fmi2SetReal without killing the instance).
    """

    def setter(value):
        try:
            v = float(value)
        except (TypeError, ValueError):
            v = float("nan")
        if not math.isfinite(v):
            slave.log(f"{name}: rejected non-finite value {value!r}; the previous value "
                      f"{_current(slave, name)!r} is kept and the next step is refused",
                      Fmi2Status.error)
            slave.bad_inputs.add(name)
            return
        slave.bad_inputs.discard(name)
        store(v)

    return setter


def _current(slave, name):
    for v in slave.vars.values():
        if v.name == name:
            try:
                return v.getter()
            except Exception:  # noqa: BLE001 - only for the message
                return None
    return None


def begin_step(slave, current_time, step_size):
    """Common checks of ``do_step``; returns (t, h) or None after logging why not.

    Refuses a failed instance, pending non-finite inputs, a step that is not finite and
    positive, and a communication point that does not continue the last step
    (``slave._t_now``, which this advances to t + h).
    """
    if slave.failed:
        slave.log(f"refusing to step: {slave.failed}", Fmi2Status.error)
        return None
    if slave.bad_inputs:
        slave.log(f"refusing to step: non-finite value set for {sorted(slave.bad_inputs)}",
                  Fmi2Status.error)
        return None
    h = float(step_size)
    if not (math.isfinite(h) and h > 0.0):
        slave.log(f"do_step: communication step must be > 0, got {step_size!r}",
                  Fmi2Status.error)
        return None
    t = float(current_time)
    if abs(t - slave._t_now) > 1e-9 * max(1.0, abs(t)):
        slave.log(f"do_step: communication point {t!r} s does not continue the last step, "
                  f"which ended at {slave._t_now!r} s", Fmi2Status.error)
        return None
    slave._t_now = t + h
    return t, h


# Entry points shared by the slaves (assigned as class attributes: pythonfmu's C layer finds the
# slave class by the literal "class X(Fmi2Slave):", so a mixin base is not possible).
def setup_experiment(slave, start_time, stop_time=None, tolerance=None):
    """fmi2SetupExperiment, guarded; the slave's ``_setup(start_time)`` does the work."""
    return guarded(slave, "setup_experiment", slave._setup, start_time)


def exit_initialization_mode(slave):
    """fmi2ExitInitializationMode, guarded; the slave's ``_initialize()`` does the work."""
    return guarded(slave, "exit_initialization_mode", slave._initialize)


def do_step(slave, current_time, step_size):
    """fmi2DoStep, guarded; the slave's ``_do_step(t, h)`` does the work."""
    return guarded(slave, "do_step", slave._do_step, current_time, step_size)


def getter(slave, name):
    """Getter of attribute ``name``."""
    return lambda: getattr(slave, name)


def store(slave, name):
    """Setter of attribute ``name`` (for :func:`finite_setter`)."""
    return lambda v: setattr(slave, name, v)


def load_resource_json(resources, filename: str, module_file: str):
    """A JSON file from the FMU's resources folder (or beside ``module_file``), else None."""
    import json
    from pathlib import Path

    for p in ([Path(resources) / filename] if resources else []) + [
            Path(module_file).with_name(filename)]:
        if p.exists():
            return json.loads(p.read_text())
    return None


#: The interface shared by the vibration-controller FMUs (H-infinity in C, HHC in Python), as
#: data: (name, type, causality, variability, initial, unit, display unit, start, description).
#: The pythonfmu slaves register it with :func:`add_controller_interface`; the C FMU's variable
#: table and modelDescription are generated from it (cosim/cfmu).
CONTROLLER_INTERFACE = (
    ("Fz_4c", "Real", "input", "continuous", None, "N", None, 0.0,
     "measured 4/rev cosine harmonic of the vertical hub force"),
    ("Fz_4s", "Real", "input", "continuous", None, "N", None, 0.0,
     "measured 4/rev sine harmonic of the vertical hub force"),
    ("engage_time", "Real", "parameter", "fixed", None, "s", None, 7.0,
     "time at which the controller starts acting (outputs zero before)"),
    ("flap_limit", "Real", "parameter", "fixed", None, "rad", "deg", math.radians(2.0),
     "limit of the commanded flap amplitude sqrt(eta_4c^2 + eta_4s^2)"),
    ("enabled", "Boolean", "parameter", "fixed", None, None, None, True,
     "false: the outputs stay zero (open loop)"),
    ("eta_4c", "Real", "output", "continuous", "calculated", "rad", "deg", None,
     "4/rev cosine flap command"),
    ("eta_4s", "Real", "output", "continuous", "calculated", "rad", "deg", None,
     "4/rev sine flap command"),
    ("saturated", "Boolean", "output", "discrete", "calculated", None, None, None,
     "true while the flap limit acts"),
    ("engaged", "Boolean", "output", "discrete", "calculated", None, None, None,
     "true once engage_time is reached (and enabled)"),
)


def add_controller_interface(slave, descriptions: dict | None = None) -> None:
    """Register :data:`CONTROLLER_INTERFACE` on a pythonfmu slave (attributes of the same names).

    ``descriptions`` overrides the description of some variables (name -> text).
    """
    C, V, Ini = Fmi2Causality, Fmi2Variability, Fmi2Initial
    for name, typ, caus, var, ini, unit, disp, start, doc in CONTROLLER_INTERFACE:
        doc = (descriptions or {}).get(name, doc)
        kw = {"causality": getattr(C, caus), "variability": getattr(V, var),
              "description": doc, "initial": None if ini is None else getattr(Ini, ini)}
        if typ == "Real":
            setattr(slave, name, 0.0 if start is None else float(start))
            if caus in ("input", "parameter"):
                add_attribute_real(slave, name, unit=unit or "1", display_unit=disp, **kw)
            else:
                add_real(slave, name, unit=unit or "1", display_unit=disp,
                         getter=getter(slave, name), **kw)
        else:
            setattr(slave, name, bool(start))
            setter = ((lambda n: lambda v: setattr(slave, n, bool(v)))(name)
                      if caus == "parameter" else None)
            add_boolean(slave, name, getter=(lambda n: lambda: getattr(slave, n))(name),
                        setter=setter, **kw)


def guarded(slave, what: str, func, *args):
    """Run ``func``; on an exception log it with traceback as fmi2Error and return False."""
    try:
        result = func(*args)
        return True if result is None else result
    except Exception as exc:  # noqa: BLE001 - an FMU must never raise into its host
        slave.failed = f"{what}: {type(exc).__name__}: {exc}"
        slave.log(f"{slave.failed}\n{traceback.format_exc()}", Fmi2Status.error)
        return False


__all__ = ["CONTROLLER_INTERFACE", "Fmi2Causality", "Fmi2Initial", "Fmi2Status", "Fmi2Variability",
           "UNITS", "add_attribute_real", "add_boolean", "add_controller_interface",
           "add_integer", "add_real", "begin_step", "do_step", "exit_initialization_mode",
           "finite_setter", "fmi_unit", "getter", "guarded", "load_resource_json",
           "setup_experiment", "store"]
