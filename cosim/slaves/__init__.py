"""pythonfmu slave scripts (one per FMU) and their shared FMI helpers.

Each FMU bundles its script and a copy of :mod:`fmi_support` under names unique to that FMU
(see ``cosim/fmu_build.py``), because two pythonfmu FMUs that import a module of the same name
share it in one process.
"""
