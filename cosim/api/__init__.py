"""The toolkit as a library: what every ``obc`` command does, a script can call.

Each function builds what it needs in the build folder (:class:`cosim.pipeline.Pipeline`:
stamped, rebuilt when stale), does its work and returns its document (a dict, as written to
the JSON file) or result object.  Names carry their units (``speed_kt``, ``duration_s``);
everything inside is SI.  ``progress`` is called with each progress line (None: silent).
"""

from cosim.api.build import (
    analyze,
    build_controller_fmu,
    build_fmus,
    build_fmus_into,
    controller_model_identifier,
    design,
    export_controller_fmu,
    identify,
    margins,
    pipeline,
    t_matrix,
    trim,
    validate_plants,
)
from cosim.api.runs import (
    communication_step_s,
    controller_artefact,
    export_ssp,
    rotor_artefact,
    run,
)
from cosim.api.sweeps import campaign, compare, robustness, verify

__all__ = ["analyze", "build_controller_fmu", "build_fmus", "build_fmus_into", "campaign",
           "communication_step_s", "compare", "controller_artefact",
           "controller_model_identifier", "design", "export_controller_fmu", "export_ssp",
           "identify", "margins", "pipeline", "robustness", "rotor_artefact", "run",
           "t_matrix", "trim", "validate_plants", "verify"]
