"""The build steps of the library face: trim, analysis, FMUs, identification, design and
margins (through the build graph of ``build/``)."""

from __future__ import annotations

from pathlib import Path

from cosim.errors import UsageError
from cosim.files import BUILD, read_json, write_json


def silent(_line: str) -> None:
    """A progress callback that says nothing."""


def pipeline(build: Path = BUILD, progress=None, figures: Path | None = None, **kw):
    """The build graph of ``build`` on the rotor FMU's grid and the default speeds.

    Returns
    -------
    cosim.pipeline.Pipeline
    """
    from cosim.pipeline import Pipeline
    from fmu_rotor.model import DEFAULT_STEPS_PER_REV
    from fmu_rotor.trim import TRIM_SPEEDS_KT

    return Pipeline(Path(build), steps_per_rev=DEFAULT_STEPS_PER_REV, speeds_kt=TRIM_SPEEDS_KT,
                    figures=None if figures is None else Path(figures),
                    progress=progress or silent, **kw)


def trim(speeds_kt, out: Path | None = None, steps_per_rev: int | None = None,
         build: Path = BUILD, progress=None) -> dict:
    """Trim the rotor at ``speeds_kt`` and merge them into the trim table.

    Parameters
    ----------
    speeds_kt : sequence of float
        Airspeeds [kt].
    out : path, optional
        The table (default ``build/trim.json``, the pipeline's stamped one).
    steps_per_rev : int, optional
        RK4 steps per revolution (default: the rotor FMU's grid).
    build : path
    progress : callable, optional

    Returns
    -------
    dict
        The written table (angles in rad, forces in N).
    """
    from cosim.pipeline import TRIM_HEADER, format_trim_row, trim_table
    from fmu_rotor.model import DEFAULT_STEPS_PER_REV

    say = progress or silent
    n = DEFAULT_STEPS_PER_REV if steps_per_rev is None else steps_per_rev
    path = Path(out) if out is not None else Path(build) / "trim.json"
    if path.resolve() == (Path(build) / "trim.json").resolve() and n == DEFAULT_STEPS_PER_REV:
        pipeline(build, progress).make("trim", speeds_kt=speeds_kt)  # merged, stamped
    else:
        say(f"Trimming at {', '.join(f'{v:g}' for v in speeds_kt)} kt (moment trim, zero flap, "
            f"{n} RK4 steps/rev)")
        say(TRIM_HEADER)
        trim_table(path, speeds_kt, n, merge=True, progress=lambda r: say(format_trim_row(r)))
    return read_json(path)


def analyze(speeds_kt=None, model: str | None = None, trim_table: Path | None = None,
            steps_per_rev: int | None = None, build: Path = BUILD,
            figures: Path | None = None, out: Path | None = None, progress=None) -> dict:
    """What the rotor model gives (:mod:`cosim.studies.analyze`).

    Without ``model``: the paper model's blade frequencies and 1 deg flap-step authorities at
    ``speeds_kt`` (default: the trim speeds) -> ``out`` (``build/rotor_analysis.json``).  With
    ``model``: its vibration table (0-100 kt in 10 kt steps by default) -> one
    ``build/vibration_<name>.json`` per model and a figure; for ``vibration`` also the elastic
    blade's modes.

    Returns
    -------
    dict
        The analysis document, or ``{"tables": {name: table}, "figure": path, ...}``.
    """
    from cosim.studies import analyze as an
    from fmu_rotor.model import DEFAULT_STEPS_PER_REV
    from fmu_rotor.trim import TRIM_SPEEDS_KT

    say = progress or silent
    figs = Path(figures) if figures is not None else Path(build) / "figures"
    if model is not None:
        speeds = speeds_kt if speeds_kt is not None else [10.0 * i for i in range(11)]
        tables, fig = an.vibration_tables(model, speeds, Path(build), figs, progress=say)
        say(f"wrote {fig}")
        doc = {"tables": tables, "figure": str(fig)}
        if model == "vibration":
            modes, fan = an.elastic_blade_modes(Path(build), figs)
            for line in an.blade_modes_lines(modes):
                say(line)
            say(f"wrote {Path(build) / 'blade_modes.json'} and {fan}")
            doc["blade_modes"] = modes
        return doc
    path = Path(out) if out is not None else Path(build) / "rotor_analysis.json"
    report = an.rotor_analysis(speeds_kt if speeds_kt is not None else TRIM_SPEEDS_KT,
                               Path(trim_table) if trim_table else Path(build) / "trim.json",
                               steps_per_rev or DEFAULT_STEPS_PER_REV, path)
    for line in an.rotor_analysis_lines(report):
        say(line)
    return report


def _same(path, default: Path) -> bool:
    return path is None or Path(path).resolve() == Path(default).resolve()


def controller_model_identifier(path: Path) -> str:
    """The model identifier of the C controller FMU of a controller document: the pipeline's
    names for its own documents (``controller.json`` -> HinfController, ``controller_tuned``
    -> HinfControllerTuned, ``controller_all`` -> HinfControllerAll), else
    ``HinfController_<file stem>`` with the stem reduced to a C identifier."""
    import re

    stem = Path(path).stem
    known = {"controller": "HinfController", "controller_tuned": "HinfControllerTuned",
             "controller_all": "HinfControllerAll"}
    return known.get(stem) or "HinfController_" + (re.sub(r"\W", "_", stem) or "custom")


def build_controller_fmu(controller: Path, dest: Path = BUILD, progress=None) -> Path:
    """The C controller FMU of the document ``controller`` in ``dest``, named by
    :func:`controller_model_identifier` (beside the pipeline's FMUs, never replacing them).

    Raises
    ------
    UsageError
        A missing document.
    PipelineError
        A document that is not valid JSON.
    """
    from cosim.fmus.hinf import build_hinf_fmu

    controller = Path(controller)
    if not controller.is_file():
        raise UsageError(f"--controller {controller}: no such controller document (make one "
                         "with 'obc design --out FILE')")
    read_json(controller, fix="fix it or pass another --controller")
    fmu = build_hinf_fmu(Path(dest), controller,
                         model_identifier=controller_model_identifier(controller))
    (progress or silent)(f"built {fmu} ({fmu.stat().st_size / 1e3:.0f} kB) from {controller}")
    return fmu


def build_fmus(build: Path = BUILD, force: bool = False, dest: Path | None = None,
               trim_table: Path | None = None, controller: Path | None = None,
               progress=None) -> dict[str, Path]:
    """Make the rotor FMU and, when their inputs exist, the H-infinity and HHC controller FMUs
    in ``build`` (stamped; ``force``: rebuilt even when fresh); with another ``dest``,
    ``trim_table`` or ``controller`` document, a plain build into ``dest`` instead.

    Returns
    -------
    dict
        Artefact name (or FMU file name) -> FMU path.
    """
    say = progress or silent
    b = Path(build)
    if not _same(controller, b / "controller.json"):
        # an explicit controller document: its own FMU beside the pipeline's, nothing else
        fmu = build_controller_fmu(Path(controller), Path(dest or b), progress=say)
        return {fmu.name: fmu}
    if not (_same(dest, b) and _same(trim_table, b / "trim.json")):
        ctrl = b / "controller.json"
        plants = b / "plants.json"
        paths = build_fmus_into(Path(dest or b), Path(trim_table or b / "trim.json"),
                                ctrl if ctrl.exists() else None,
                                plants if plants.exists() else None, progress=say)
        return {p.name: p for p in paths}
    pipe = pipeline(build, progress)
    targets = ["rotor_fmu"]
    if pipe.path("controller").exists():
        targets.append("hinf_fmu")
    else:
        say(f"{pipe.path('controller')} missing: building the rotor FMU only ('obc design' "
            "makes the controller, 'obc run' makes everything)")
    if pipe.path("plants").exists():
        targets.append("hhc_fmu")
    if force:
        for t in targets:
            pipe.make(t)
    paths = pipe.ensure(targets)
    for t in targets:
        say(f"{paths[t]} is up to date")
    return {t: paths[t] for t in targets}


def build_fmus_into(dest: Path, trim_table: Path, controller: Path | None,
                    plants: Path | None, progress=None) -> list[Path]:
    """A plain build of the FMUs into another folder ``dest`` (no stamps), each validated.

    Raises
    ------
    UsageError
        A missing trim table.
    RuntimeError
        A build that fails or an FMU that fmpy's ``validate_fmu`` rejects.
    """
    from fmpy.validation import validate_fmu

    from cosim.pipeline.fmu_build import build_fmus as build

    say = progress or silent
    if not Path(trim_table).exists():
        raise UsageError(f"{trim_table} missing: make it with 'obc trim --out {trim_table}'")
    read_json(trim_table, fix="fix it or pass another --trim")
    if controller is not None:
        read_json(controller, fix="fix it or pass another --controller")
    paths = build(Path(dest), Path(trim_table), controller, plants)
    for p in paths:
        problems = validate_fmu(str(p))
        if problems:
            raise RuntimeError(f"{p} failed fmpy's validate_fmu: {problems[0]}")
        say(f"built {p} ({p.stat().st_size / 1e3:.0f} kB, fmpy validate_fmu: valid)")
    return paths


def identify(speeds_kt, fmu: Path | None = None, out: Path | None = None, model: str = "paper",
             build: Path = BUILD, figures: Path | None = None, loads: str = "fz",
             progress=None, metric: str | None = None) -> dict:
    """Identify the 2x2 4/rev Fz models (and with ``loads = "all"`` the 10x6 all-loads
    models) at ``speeds_kt``, merged into the document like the trim table.

    With the default files, through the pipeline of ``model`` and ``metric`` (stamped: the
    designs follow): ``build/plants.json`` and ``build/plants_all.json`` for the paper model
    on eq. 10, ``build/plants_vibration.json`` ... for another
    (:meth:`cosim.pipeline.Pipeline.file_name`); with another rotor FMU or ``out``, into
    ``out`` (both models in one document).  ``metric`` is the vertical force identified
    (:mod:`cosim.sim.metric`; default ``eq10`` for the paper model, ``hub`` for the others).

    Returns
    -------
    dict
        The plants document (with the ``mimo`` entry for ``loads = "all"``) and its ``path``.
    """
    if loads not in ("fz", "all"):
        raise UsageError(f"--loads {loads}: must be fz or all")
    from cosim.pipeline import numba_cache_is_cold
    from cosim.sim.metric import resolve_metric
    from cosim.studies.identify import merge_conditions, run, run_all

    try:
        metric = resolve_metric(metric, model)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    say = progress or silent
    b = Path(build)
    fmu = Path(fmu) if fmu is not None else b / "EC145Rotor.fmu"
    pipe = pipeline(build, progress, figures, model=model, metric=metric)
    path = Path(out) if out is not None else pipe.path("plants")
    default_fmu = fmu.resolve() == (b / "EC145Rotor.fmu").resolve()
    if default_fmu and path.resolve() == pipe.path("plants").resolve():
        # the build's own plants (stamped: the designs follow), for any model and metric
        pipe.make("plants", speeds_kt=speeds_kt)
        doc = dict(read_json(path), path=str(path))
        if loads == "all":
            pipe.make("plants_all", speeds_kt=speeds_kt)
            doc["mimo"] = read_json(pipe.path("plants_all"))["mimo"]
        return doc
    if default_fmu:
        pipe.ensure(["rotor_fmu"])
    elif not fmu.exists():
        raise UsageError(f"{fmu}: no such FMU")
    if numba_cache_is_cold():
        say("  (first load of this rotor core on this machine: numba compiles its kernels, "
            "about 15 s, cached for later runs)")
    old = None
    if path.exists():  # merged like the trim table, when it is the same model and metric
        try:
            old = read_json(path)
        except Exception:  # noqa: BLE001 - an unreadable document is replaced
            old = None
        if old is not None and (old.get("model", "paper"), old.get("metric", "eq10")) != (
                model, metric):
            say(f"  {path} held the {old.get('model', 'paper')} model on "
                f"{old.get('metric', 'eq10')}: replaced")
            old = None
    figs = pipe.figures
    doc = run(fmu, speeds_kt, path, figs, model=model, progress=say, metric=metric)
    if loads == "all":
        doc = run_all(fmu, speeds_kt, path, figs, model=model, progress=say, metric=metric)
    if old is not None:
        if "mimo" in old and "mimo" not in doc:
            doc["mimo"] = old["mimo"]  # the all-loads models of other runs, kept
        doc = merge_conditions(old, doc)
        write_json(path, doc)
    return dict(doc, path=str(path))



def validate_plants(speeds_kt=(20.0, 60.0), model: str = "vibration",
                    metric: str | None = None, omegas_rad_s=None, out: Path | None = None,
                    build: Path = BUILD, figures: Path | None = None, progress=None) -> dict:
    """Check the identified 2x2 plants' frequency response against sine experiments.

    At each speed: the 1 deg step experiments fitted with 4 poles (the pipeline's form) and
    with 8 poles behind the one-revolution window, and one sine experiment per input and
    frequency (:func:`cosim.sim.experiments.run_sines`, 0.2 deg); each element's error in the
    loop's band (0-12 rad/s) and above it (20-50 rad/s) (:mod:`cosim.studies.validation`).
    About 45 s per speed on the vibration model.

    Parameters
    ----------
    speeds_kt : sequence of float
    model, metric : str
        Rotor model and vertical-force metric (:mod:`cosim.sim.metric`; default the model's).
    omegas_rad_s : sequence of float, optional
        Frequencies of the harmonic amplitudes [rad/s] (default
        :data:`cosim.sim.experiments.SINE_OMEGAS_RAD_S`, 0.5-50 rad/s).
    out : Path, optional
        Default ``build/plant_validation_<model>.json``.

    Returns
    -------
    dict
        The document (:func:`cosim.studies.validation.run`) and its ``path``.
    """
    from cosim.sim.experiments import SINE_OMEGAS_RAD_S
    from cosim.sim.metric import resolve_metric
    from cosim.studies import validation

    try:
        metric = resolve_metric(metric, model)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    from cosim import checks

    speeds = checks.speeds([float(v) for v in ([speeds_kt] if isinstance(speeds_kt, (int, float))
                                               else speeds_kt)], "speeds_kt")
    if not speeds:
        raise UsageError("speeds_kt: at least one airspeed [kt]")
    pipe = pipeline(build, progress, figures, model=model, metric=metric)
    fmu = pipe.ensure(["rotor_fmu"])["rotor_fmu"]
    out = Path(out) if out is not None else Path(build) / f"plant_validation_{model}.json"
    try:
        return validation.run(fmu, speeds, out, model=model,
                              metric=metric, omegas_rad_s=omegas_rad_s or SINE_OMEGAS_RAD_S,
                              figures=pipe.figures, progress=progress or silent)
    except ValueError as exc:
        raise UsageError(str(exc)) from None

def design(speed_kt: float = 60.0, preset: str = "paper", plants: Path | None = None,
           trim_table: Path | None = None, out: Path | None = None, build: Path = BUILD,
           figures: Path | None = None, progress=None, model: str = "paper",
           metric: str | None = None) -> dict:
    """The mixed-sensitivity H-infinity design on the model identified at ``speed_kt``.

    With the default files, through the pipeline of ``model`` and ``metric``
    (:mod:`cosim.sim.metric`): ``build/controller.json`` (or ``controller_<preset>.json``)
    for the paper model on eq. 10, ``controller_vibration.json`` ... for another (its own
    plants identified first, and its controller FMU remade when next needed).

    Returns
    -------
    dict
        The controller document and its ``path``.
    """
    from cosim.studies.design import run, table_lines

    say = progress or silent
    b = Path(build)
    name = "controller" if preset == "paper" else f"controller_{preset}"
    try:
        pipe = pipeline(build, progress, figures, model=model, metric=metric)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    plants = Path(plants) if plants is not None else pipe.path("plants")
    trim_table = Path(trim_table) if trim_table is not None else b / "trim.json"
    path = Path(out) if out is not None else pipe.path(name)
    if (plants.resolve() == pipe.path("plants").resolve()
            and trim_table.resolve() == (b / "trim.json").resolve()
            and path.resolve() == pipe.path(name).resolve()):
        pipe.make(name, design_speed_kt=speed_kt)
        return dict(read_json(path), path=str(path))
    if not plants.exists():
        raise UsageError(f"{plants} missing: make it with 'obc identify --out {plants}'")
    read_json(plants, fix="fix it or pass another --plants")
    figs = Path(figures) if figures is not None else b / "figures"
    doc = run(plants, trim_table, path, figs, speed_kt, preset=preset)
    for line in table_lines(doc):
        say(line)
    return dict(doc, path=str(path))


def margins(controller: str = "hinf", nonlinear: bool = False, out: Path | None = None,
            build: Path = BUILD, figures: Path | None = None, progress=None) -> dict:
    """Disk margins, mu and order reduction of an H-infinity controller (``hinf`` or
    ``hinf-tuned``); ``nonlinear``: the reduced orders also on the nonlinear rotor FMU."""
    from cosim.sim.controllers import CONTROLLERS
    from cosim.studies.margins import run, summary_lines

    say = progress or silent
    if controller not in ("hinf", "hinf-tuned"):
        raise UsageError(f"controller {controller!r}: margins are for hinf or hinf-tuned")
    doc_name = "controller" if controller == "hinf" else "controller_tuned"
    fmu = CONTROLLERS[controller].artefact
    paths = pipeline(build, progress).ensure(
        ["plants", doc_name] + (["rotor_fmu", fmu] if nonlinear else []))
    path = Path(out) if out is not None else Path(build) / f"robust_{controller}.json"
    fig_dir = (Path(figures) if figures is not None else Path(build) / "figures") \
        / f"robust_{controller}"
    res = run(paths["plants"], paths[doc_name], path, fig_dir,
              rotor_fmu=paths.get("rotor_fmu"), controller_fmu=paths.get(fmu), progress=say)
    for line in summary_lines(res):
        say(line)
    res["figure_dir"], res["path"] = str(fig_dir), str(path)
    return res


def export_controller_fmu(K, path: Path, inputs=("Fz_4c", "Fz_4s"),
                          outputs=("eta_4c", "eta_4s"), fmi_version: int = 2,
                          model_identifier: str | None = None) -> Path:
    """A python-control controller as a C controller FMU (no Python at run time), for this
    project's master and any FMI tool.

    Parameters
    ----------
    K : control.StateSpace or control.TransferFunction
        Continuous time, paper sign ``u = K y``: inputs the measured harmonics (N, N m),
        outputs the flap commands (rad).  The FMU runs its zero-order-hold discretisation at
        the communication step, as :class:`cosim.sim.pycontrol.StateSpaceController` does.
    path : path
        The FMU to write (``.fmu``); its stem is the model identifier unless given.
    inputs, outputs : sequence of str
        K's input and output names (the channels of the control problem).
    fmi_version : {2, 3}
    model_identifier : str, optional
        A C identifier.

    Returns
    -------
    Path
        The FMU.

    Raises
    ------
    UsageError
        A discrete-time K, K of other sizes than the names, or a bad identifier.
    """
    import json
    import re
    import shutil
    import tempfile

    import control
    import numpy as np

    from cosim.fmus.hinf import CONVENTION, build_hinf_fmu

    Kc = control.ss(K)
    if Kc.isdtime(strict=True):
        raise UsageError("K is discrete-time: export the continuous controller (the FMU "
                         "discretises it at its communication step)")
    if Kc.ninputs != len(inputs) or Kc.noutputs != len(outputs):
        raise UsageError(f"K is {Kc.noutputs}x{Kc.ninputs}, the names "
                         f"{len(outputs)}x{len(inputs)}")
    path = Path(path)
    ident = model_identifier or path.stem.replace("-fmi3", "")
    if not re.fullmatch(r"[A-Za-z_]\w*", ident):
        raise UsageError(f"model identifier {ident!r}: must be a C identifier")
    doc = {"description": "A python-control controller exported by "
                          "cosim.api.export_controller_fmu.", "convention": CONVENTION,
           "A": np.asarray(Kc.A, float).tolist(), "B": np.asarray(Kc.B, float).tolist(),
           "C": np.asarray(Kc.C, float).tolist(), "D": np.asarray(Kc.D, float).tolist(),
           "inputs": list(inputs), "outputs": list(outputs),
           "gamma": 0.0,  # not an H-infinity design: the FMU's gamma variable reads 0
           "order": int(Kc.nstates)}
    with tempfile.TemporaryDirectory(prefix="obc-export-") as tmp:
        src = Path(tmp) / "controller.json"
        src.write_text(json.dumps(doc))
        fmu = build_hinf_fmu(Path(tmp), src, model_identifier=ident, fmi_version=fmi_version)
        path.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(fmu, path)
    return path


def t_matrix(speed_kt: float = 60.0, loads: str = "fz", build: Path = BUILD,
             progress=None):
    """The T-matrix (quasi-static flap -> 4/rev load gains, N/rad) of the model identified at
    ``speed_kt`` (made by the pipeline when missing): the plant an HHC or an integral
    controller inverts.

    Returns
    -------
    numpy.ndarray
        (2, 2) for ``loads = "fz"`` (Fz_4c, Fz_4s by eta_4c, eta_4s), (10, 6) for ``"all"``.
    """
    from controller.hhc import t_matrix as t_of
    from controller.plants import load_mimo_models, load_models

    name = "plants" if loads == "fz" else "plants_all"
    path = pipeline(build, progress).ensure([name])[name]
    models = load_models(path) if loads == "fz" else load_mimo_models(path)
    found = [m for m in models if abs(m.speed_kt - speed_kt) < 1e-9]
    if not found:
        raise UsageError(f"speed_kt {speed_kt:g}: no identified model there (identified: "
                         f"{', '.join(f'{m.speed_kt:g}' for m in models)} kt)")
    return t_of(found[0])
