"""obc-hinf: on-blade vibration control of the EC-145 rotor, as a library.

The same functions the ``obc`` command line calls (units in the names: ``speed_kt``,
``duration_s``; SI inside).  Each builds what it needs in ``build/`` first (trim, rotor FMU,
identification, design, controller FMUs: stamped and rebuilt only when stale).

Runs
    run(speed_kt=100, controller="hinf", model="paper", duration_s=20, engage_s=7, ...)
        The closed loop: rotor FMU + controller (a name, a controller FMU, or your own
        Python object) -> RunResult (``summary()``, ``time``, ``signal(name)``,
        ``dataframe()``, ``plot()``, the CSV ``log`` and the ``figures``).
    Actuator(gain=1, phase_rad=0, delay_s=0, noise_N=0)
        Actuator and measurement errors between the rotor and the controller.
    IntegralController(T, gain_per_s), StateSpaceController(K)
        Python controllers for ``run(controller=...)``; any object with ``reset()`` and
        ``step(t, h, measurements) -> commands`` works (``cosim.sim.pycontrol``).
    export_controller_fmu(K, path)
        A python-control controller as a C controller FMU (no Python at run time).
    t_matrix(speed_kt=60)
        The identified quasi-static flap -> 4/rev load gains (N/rad).
    communication_step_s()
        The master's step (1/16 revolution): what a discrete-time controller is made for.

Build and design
    trim(speeds_kt), analyze(...), build_fmus(...), identify(speeds_kt), design(speed_kt,
    preset), margins(controller), validate_plants(speeds_kt, model): the identified plants
    against sine experiments

Sweeps (Dask)
    campaign(speeds_kt, ...), compare(speeds_kt, ...), robustness(...), verify(speeds_kt, ...)

Every function's docstring gives its parameters with their units; ``cosim.api`` holds them
all.  The physics (``fmu_rotor``) and the control design (``controller``) are plain
numpy/scipy/python-control packages of their own.
"""

from __future__ import annotations

#: name -> module of the package face (imported on first use: ``import cosim`` stays light)
_FACE = {
    "run": "cosim.api", "trim": "cosim.api", "analyze": "cosim.api",
    "build_fmus": "cosim.api", "identify": "cosim.api", "design": "cosim.api",
    "margins": "cosim.api", "campaign": "cosim.api", "compare": "cosim.api",
    "robustness": "cosim.api", "verify": "cosim.api", "export_ssp": "cosim.api",
    "export_controller_fmu": "cosim.api", "t_matrix": "cosim.api",
    "communication_step_s": "cosim.api", "validate_plants": "cosim.api",
    "Actuator": "cosim.sim.master", "CoSimError": "cosim.sim.master",
    "IntegralController": "cosim.sim.pycontrol", "StateSpaceController": "cosim.sim.pycontrol",
    "RunResult": "cosim.studies.metrics", "UsageError": "cosim.errors",
}

__all__ = sorted(_FACE)


def __getattr__(name: str):
    if name in _FACE:
        import importlib

        value = getattr(importlib.import_module(_FACE[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'cosim' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_FACE))
