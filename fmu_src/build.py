"""Build dist/HypoidGearPair.fmu: pythonfmu build, modelDescription post-processing, fmpy validation.

pythonfmu 0.7 writes neither units nor ModelStructure/InitialUnknowns; both are
added here (UnitDefinitions, a unit on every Real, InitialUnknowns for the
calculated parameters). hbm_core is bundled in resources/, so the FMU runs in
any Python with numpy and scipy (numba optional: without it the integrator runs
as plain Python, slower).
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import shutil
import sys
import tempfile
import zipfile
from pathlib import Path
from xml.dom import minidom
from xml.etree import ElementTree as ET

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
SCRIPT = HERE / "hypoid_gear_pair.py"

# unit name -> SI base-unit exponents
UNIT_DEFS = {
    "1": {}, "rad": {"rad": "1"}, "s": {"s": "1"}, "rad/s": {"rad": "1", "s": "-1"}, "m": {"m": "1"},
    "N": {"kg": "1", "m": "1", "s": "-2"}, "N.m": {"kg": "1", "m": "2", "s": "-2"},
    "N/m": {"kg": "1", "s": "-2"}, "kg.m2": {"kg": "1", "m": "2"},
}


def _units_of_script():
    spec = importlib.util.spec_from_file_location("_hgp_units", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    sys.path.insert(0, str(ROOT))
    try:
        spec.loader.exec_module(mod)
        mod.HypoidGearPair(instance_name="units", resources=str(HERE))
    finally:
        sys.path.remove(str(ROOT))
    return dict(mod.UNITS)


def postprocess(xml_bytes: bytes, units: dict) -> bytes:
    root = ET.fromstring(xml_bytes)
    for el in root.iter():  # drop the pretty-printing whitespace before printing again
        if el.text is not None and not el.text.strip():
            el.text = None
        if el.tail is not None and not el.tail.strip():
            el.tail = None
    ud = ET.Element("UnitDefinitions")
    for name, exps in UNIT_DEFS.items():
        u = ET.SubElement(ud, "Unit", {"name": name})
        ET.SubElement(u, "BaseUnit", exps)
    cs = root.find("CoSimulation")
    root.insert(list(root).index(cs) + 1, ud)
    index_of = {}
    for i, sv in enumerate(root.find("ModelVariables")):
        index_of[sv.get("name")] = i + 1
        real = sv.find("Real")
        if real is not None and sv.get("name") in units:
            real.set("unit", units[sv.get("name")])
    ms = root.find("ModelStructure")
    calc = [sv.get("name") for sv in root.find("ModelVariables")
            if sv.get("initial") in ("calculated", "approx") and sv.get("causality") in ("output", "calculatedParameter")]
    if calc:
        iu = ET.SubElement(ms, "InitialUnknowns")
        for name in calc:
            ET.SubElement(iu, "Unknown", {"index": str(index_of[name])})
    return minidom.parseString(ET.tostring(root, "utf-8")).toprettyxml(indent="  ", encoding="UTF-8")


def build(dest: str | os.PathLike = "dist", validate: bool = True, quiet: bool = False):
    """Build and post-process the FMU; returns (path, problems)."""
    from pythonfmu.builder import FmuBuilder
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    units = _units_of_script()
    with tempfile.TemporaryDirectory(prefix="hgp_build_") as tmp:
        tmp = Path(tmp)
        # a clean copy of the library (no caches) to bundle
        shutil.copytree(ROOT / "hbm_core", tmp / "hbm_core", ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
        raw = FmuBuilder.build_FMU(SCRIPT, dest=tmp, project_files=[tmp / "hbm_core"],
                                   canGetAndSetFMUstate=True, canSerializeFMUstate=True)
        out = dest / "HypoidGearPair.fmu"
        part = dest / ".HypoidGearPair.fmu.part"
        with zipfile.ZipFile(raw) as zin, zipfile.ZipFile(part, "w", zipfile.ZIP_DEFLATED) as zout:
            for item in zin.infolist():
                data = zin.read(item.filename)
                if item.filename == "modelDescription.xml":
                    data = postprocess(data, units)
                zout.writestr(item, data)
        os.replace(part, out)  # atomic
    problems = []
    if validate:
        from fmpy.validation import validate_fmu
        problems = validate_fmu(str(out))
    if not quiet:
        print(f"built {out.resolve()}")
        print("fmpy validate: " + ("no problems" if not problems else f"{len(problems)} problem(s)"))
        for p in problems:
            print("  " + p)
    return out, problems


def main(argv=None):
    ap = argparse.ArgumentParser(prog="build_fmu.py", description="Build dist/HypoidGearPair.fmu (pythonfmu) "
                                 "with hbm_core bundled, post-process and validate it with fmpy.")
    ap.add_argument("--out", default="dist", help="destination folder (default dist)")
    ap.add_argument("--no-validate", action="store_true")
    ap.add_argument("-q", "--quiet", action="store_true")
    a = ap.parse_args(argv)
    _, problems = build(a.out, not a.no_validate, a.quiet)
    return 1 if problems else 0
