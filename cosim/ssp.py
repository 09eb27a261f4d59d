"""``obc export-ssp``: the closed loop as an SSP 1.0 package (both FMUs, connections,
parameters), so that any SSP-capable tool runs the same system as ``obc run``."""

from __future__ import annotations

import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

from fmu_rotor.trim import KNOT

NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}
CONNECTIONS = (("rotor", "Fz_4c", "controller", "Fz_4c"), ("rotor", "Fz_4s", "controller", "Fz_4s"),
               ("controller", "eta_4c", "rotor", "eta_4c"),
               ("controller", "eta_4s", "rotor", "eta_4s"))


def _q(prefix, tag):
    return f"{{{NS[prefix]}}}{tag}"


def system_structure(speed_kt: float = 100.0, engage_time: float = 7.0,
                     stop_time: float = 20.0) -> bytes:
    """SystemStructure.ssd of the loop."""
    for p, uri in NS.items():
        ET.register_namespace(p, uri)
    root = ET.Element(_q("ssd", "SystemStructureDescription"),
                      {"version": "1.0", "name": "obc_loop"})
    system = ET.SubElement(root, _q("ssd", "System"), {"name": "obc_loop"})
    elements = ET.SubElement(system, _q("ssd", "Elements"))
    ports = {"rotor": [("Fz_4c", "output"), ("Fz_4s", "output"), ("eta_4c", "input"),
                       ("eta_4s", "input")],
             "controller": [("Fz_4c", "input"), ("Fz_4s", "input"), ("eta_4c", "output"),
                            ("eta_4s", "output")]}
    sources = {"rotor": "resources/EC145Rotor.fmu", "controller": "resources/HinfController.fmu"}
    parameters = {"rotor": [("airspeed", speed_kt * KNOT)],
                  "controller": [("engage_time", engage_time)]}
    for name in ("rotor", "controller"):
        comp = ET.SubElement(elements, _q("ssd", "Component"),
                             {"name": name, "source": sources[name],
                              "type": "application/x-fmu-sharedlibrary"})
        conns = ET.SubElement(comp, _q("ssd", "Connectors"))
        for port, kind in ports[name]:
            c = ET.SubElement(conns, _q("ssd", "Connector"), {"name": port, "kind": kind})
            ET.SubElement(c, _q("ssc", "Real"))
        # the parameters of this component, as an inline parameter set "initialValues"
        bindings = ET.SubElement(comp, _q("ssd", "ParameterBindings"))
        binding = ET.SubElement(bindings, _q("ssd", "ParameterBinding"))
        values = ET.SubElement(binding, _q("ssd", "ParameterValues"))
        pset = ET.SubElement(values, _q("ssv", "ParameterSet"),
                             {"version": "1.0", "name": "initialValues"})
        params = ET.SubElement(pset, _q("ssv", "Parameters"))
        for pname, value in parameters[name]:
            p = ET.SubElement(params, _q("ssv", "Parameter"), {"name": pname})
            ET.SubElement(p, _q("ssv", "Real"), {"value": repr(float(value))})
    connections = ET.SubElement(system, _q("ssd", "Connections"))
    for a, pa, b, pb in CONNECTIONS:
        ET.SubElement(connections, _q("ssd", "Connection"),
                      {"startElement": a, "startConnector": pa, "endElement": b,
                       "endConnector": pb})
    ET.SubElement(root, _q("ssd", "DefaultExperiment"),
                  {"startTime": "0", "stopTime": repr(float(stop_time))})
    ET.indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8")


def export_ssp(rotor_fmu, controller_fmu, out, **kw) -> Path:
    """Write the .ssp (a zip with SystemStructure.ssd and the FMUs under resources/)."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("SystemStructure.ssd", system_structure(**kw))
        zf.write(rotor_fmu, "resources/EC145Rotor.fmu")
        zf.write(controller_fmu, "resources/HinfController.fmu")
    return out
