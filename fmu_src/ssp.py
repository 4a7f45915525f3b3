"""An SSP 1.0 package (.ssp) of the FMU with a parameter set (.ssv): loadable by SSP tools (libcosim,
OMSimulator, fmpy's reader) to start the gear pair on its HBM orbit without any String parameter.

Layout of the archive: ``SystemStructure.ssd`` (one system, one component whose source is
``resources/<model>.fmu``, its connectors, a ParameterBinding to ``resources/<set>.ssv``, and a
DefaultExperiment with the fixed-step size as an OSP annotation, which libcosim reads); the FMU; the
parameter set. Parameters are written with the SSV type of the FMU variable they set; the choices
through the Integer twins of the Enumerations (``init_int`` ...: variables of their own, 0 = as the
Enumeration) as ``ssv:Integer`` with the item's value (the item name is in the description): an SSP
loader that only knows Real, Integer, Boolean and String (libcosim ignores Enumeration variables and
aborts on ``ssv:Enumeration``) can apply them.
"""

from __future__ import annotations

import math
import os
import zipfile
from pathlib import Path
from xml.dom import minidom
from xml.etree import ElementTree as ET

NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
      "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations"}
for _p, _u in NS.items():
    ET.register_namespace(_p, _u)


def _q(prefix, tag):
    return f"{{{NS[prefix]}}}{tag}"


def _pretty(el) -> bytes:
    return minidom.parseString(ET.tostring(el, "utf-8")).toprettyxml(indent="  ", encoding="UTF-8")


def _units_element(prefix, units, md_units):
    el = ET.Element(_q(prefix, "Units"))
    for u in sorted(units):
        unit = ET.SubElement(el, _q("ssc", "Unit"), {"name": u})
        base = md_units.get(u, {})
        ET.SubElement(unit, _q("ssc", "BaseUnit"), {k: str(v) for k, v in base.items()})
    return el


def _md(fmu_path):
    from fmpy import read_model_description
    md = read_model_description(str(fmu_path))
    variables = {v.name: v for v in md.modelVariables}
    md_units = {}
    for u in md.unitDefinitions:
        b = u.baseUnit
        md_units[u.name] = {k: getattr(b, k) for k in ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
                            if b is not None and getattr(b, k, 0)}
    enums = {t.name: t for t in md.typeDefinitions}
    return md, variables, md_units, enums


def parameter_set(fmu_path, values: dict, name: str, description: str = "") -> bytes:
    """The .ssv of ``values`` ({variable: value; an Enumeration by item name or value}) for the FMU."""
    md, variables, md_units, enums = _md(fmu_path)
    # the Integer twin of an Enumeration (its own variable, 0 = as the Enumeration) -> the Enumeration
    aliases = {f"{e.name}_int": e.name for e in variables.values()
               if e.type == "Enumeration" and variables.get(f"{e.name}_int", e).type == "Integer"}
    root = ET.Element(_q("ssv", "ParameterSet"), {"version": "1.0", "name": name, "description": description})
    params = ET.SubElement(root, _q("ssv", "Parameters"))
    used_units = set()
    for key, value in values.items():
        if key not in variables:
            raise KeyError(f"{key} is not a variable of {md.modelName}")
        v = variables[key]
        p = ET.SubElement(params, _q("ssv", "Parameter"), {"name": key})
        if v.type == "Real":
            attrs = {"value": repr(float(value))}
            if v.unit:
                attrs["unit"] = v.unit
                used_units.add(v.unit)
            ET.SubElement(p, _q("ssv", "Real"), attrs)
        elif v.type == "Enumeration" or key in aliases:
            en = variables[aliases.get(key, key)]
            items = {it.name: int(it.value) for it in enums[en.declaredType.name].items}
            k = items[value] if isinstance(value, str) else int(value)
            item = next(n for n, i in items.items() if i == k)
            p.set("description", f"{en.name} = {item} (Enumeration {en.declaredType.name}: {k})")
            ET.SubElement(p, _q("ssv", "Integer"), {"value": str(k)})
        elif v.type == "Integer":
            ET.SubElement(p, _q("ssv", "Integer"), {"value": str(int(value))})
        elif v.type == "Boolean":
            ET.SubElement(p, _q("ssv", "Boolean"), {"value": "true" if value else "false"})
        else:
            ET.SubElement(p, _q("ssv", "String"), {"value": str(value)})
    if used_units:
        root.append(_units_element("ssv", used_units, md_units))
    return _pretty(root)


def system_structure(fmu_path, component: str, ssv_name: str, connectors, start: float, stop: float,
                     step: float, name: str) -> bytes:
    """SystemStructure.ssd: one component (the FMU in resources/) with ``connectors`` and the binding."""
    md, variables, md_units, _ = _md(fmu_path)
    root = ET.Element(_q("ssd", "SystemStructureDescription"),
                      {"version": "1.0", "name": name, "generationTool": "hbm-core fmu_src/ssp.py"})
    system = ET.SubElement(root, _q("ssd", "System"), {"name": name, "description": md.description or ""})
    elements = ET.SubElement(system, _q("ssd", "Elements"))
    comp = ET.SubElement(elements, _q("ssd", "Component"),
                         {"name": component, "type": "application/x-fmu-sharedlibrary",
                          "source": f"resources/{Path(fmu_path).name}"})
    cons = ET.SubElement(comp, _q("ssd", "Connectors"))
    used_units = set()
    for c in connectors:
        v = variables[c]
        con = ET.SubElement(cons, _q("ssd", "Connector"), {"name": c, "kind": v.causality})
        attrs = {}
        if v.type == "Real" and v.unit:
            attrs["unit"] = v.unit
            used_units.add(v.unit)
        ET.SubElement(con, _q("ssc", v.type if v.type != "Enumeration" else "Integer"), attrs)
    # no parameter mapping: the names in the set are the FMU's variables
    ET.SubElement(ET.SubElement(comp, _q("ssd", "ParameterBindings")), _q("ssd", "ParameterBinding"),
                  {"source": f"resources/{ssv_name}"})
    if used_units:
        root.append(_units_element("ssd", used_units, md_units))
    de = ET.SubElement(root, _q("ssd", "DefaultExperiment"), {"startTime": repr(start), "stopTime": repr(stop)})
    ann = ET.SubElement(ET.SubElement(de, _q("ssd", "Annotations")), _q("ssc", "Annotation"),
                        {"type": "com.opensimulationplatform"})
    alg = ET.SubElement(ann, _q("osp", "Algorithm"))
    ET.SubElement(alg, _q("osp", "FixedStepAlgorithm"), {"baseStepSize": repr(step)})
    return _pretty(root)


def write_ssp(fmu_path, out, values: dict, ssv_name: str, connectors, start: float, stop: float, step: float,
              component: str = "gear", name: str | None = None, description: str = "") -> Path:
    """Write the .ssp archive (atomically) and return its path."""
    fmu_path, out = Path(fmu_path), Path(out)
    name = name or out.stem
    ssd = system_structure(fmu_path, component, ssv_name, connectors, start, stop, step, name)
    ssv = parameter_set(fmu_path, values, Path(ssv_name).stem, description)
    from hbm_core.common.atomic import atomic_open
    from .archive import zip_entry   # regular-file modes (0644), as in the FMU
    with atomic_open(out, "wb") as fh, zipfile.ZipFile(fh, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr(zip_entry("SystemStructure.ssd"), ssd)
        z.writestr(zip_entry(f"resources/{fmu_path.name}"), fmu_path.read_bytes())
        z.writestr(zip_entry(f"resources/{ssv_name}"), ssv)
    return out


#: the HBM start of the SSP: dimensionless mesh frequency and rule (at 0.6 two stable solutions coexist)
HBM_OMEGA, HBM_RULE, HBM_PERIODS, HBM_STEPS = 0.6, "stable-max", 100, 50


def hbm_start_values():
    """The parameter set of :func:`write_hbm_ssp`: physical units, pinion speed for omega~ = 0.6 at the
    FMU's start values of the physical parameters, init = hbm, hbm_branch = stable-max."""
    from .si import PHYSICAL_DEFAULTS, physical_starts
    st = physical_starts()
    return {"units_int": "physical", "frequency_input_int": "pinion_speed", "z_p": PHYSICAL_DEFAULTS["z_p"],
            "pinion_speed": st["pinion_speed"] * HBM_OMEGA / 0.5, "pinion_torque": st["pinion_torque"],
            "init_int": "hbm", "hbm_branch_int": HBM_RULE}


def write_hbm_ssp(fmu_path, out) -> Path:
    """HypoidGearPair.ssp: the FMU started on its HBM orbit at omega~ = 0.6 (physical units, pinion speed
    input), 100 mesh periods at T/50 (times in s)."""
    from .si import physical_starts
    values = hbm_start_values()
    omega_n = physical_starts()["mesh_frequency"] / 0.5
    T = 2 * math.pi / (HBM_OMEGA * omega_n)
    return write_ssp(fmu_path, out, values, "hbm_start.ssv",
                     ["pinion_speed", "pinion_torque", "x", "x_m", "mesh_force_N", "pinion_mesh_torque",
                      "gear_mesh_torque", "contact"],
                     0.0, HBM_PERIODS * T, T / HBM_STEPS,
                     description=f"start on the HBM orbit at omega~ = {HBM_OMEGA} ({HBM_RULE}), physical units")
