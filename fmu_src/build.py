"""Build dist/HypoidGearPair.fmu: pythonfmu's model description, the project's own binary, fmpy validation.

pythonfmu generates the model description from the slave (fmu_src.slave.GearPairSlave); its 0.7
binary is replaced by the project's FMI 2.0 binding (binding.c, compiled once at install by fmu_src/install_binding.py,
without Python.h or libpython: it finds a CPython >= 3.10 at run time; and runtime.py, its Python half).
pythonfmu 0.7 writes no units, no enumerations, no InitialUnknowns and no dependencies, and a new random
GUID every time; the build adds them from the slave's ``model_interface()`` (UnitDefinitions and a unit
on every Real, TypeDefinitions of the Enumerations, Outputs and InitialUnknowns with their
dependencies) and sets a GUID computed from the model description's content. documentation/index.html
is generated from the final model description (fmudoc.py). hbm_core (without cli/ and plotting/), fmu_src
(without the build and the binding's sources) and pythonfmu's slave classes are bundled in resources/ with the numba kernels compiled here once (runtime.prebuild, in a fresh process,
exactly as the FMU imports them), so that the first use on a machine of this kind compiles nothing.
"""

from __future__ import annotations

import argparse
import copy
import datetime
import hashlib
import importlib.util
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import uuid
import zipfile
from pathlib import Path
from xml.dom import minidom
from xml.etree import ElementTree as ET

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
SCRIPT = HERE / "hypoid_gear_pair.py"
BINDING = HERE / "binding.c"
RUNTIME = HERE / "runtime.py"
PACKAGES = ("hbm_core", "fmu_src")
#: what the FMU does not bundle: the command line and the plots (hbm_core), the binding's sources and this
#: build, the driveline example's C FMUs and SSP (fmu_src); the FMU's Python needs only the library and the
#: slave's package
BUNDLE_IGNORE = {"hbm_core": ("cli", "plotting"),
                 "fmu_src": ("*.c", "*.h", "build.py", "kernelcache.py", "install_binding.py", "archive.py",
                             "driveline", "driveline.py")}

# unit name -> SI base-unit exponents
UNIT_DEFS = {
    "1": {}, "rad": {"rad": "1"}, "s": {"s": "1"}, "rad/s": {"rad": "1", "s": "-1"}, "m": {"m": "1"},
    "m/s": {"m": "1", "s": "-1"}, "N": {"kg": "1", "m": "1", "s": "-2"}, "N.m": {"kg": "1", "m": "2", "s": "-2"},
    "N/m": {"kg": "1", "s": "-2"}, "kg.m2": {"kg": "1", "m": "2"}, "N.s/m": {"kg": "1", "s": "-1"},
}
#: namespace of the deterministic GUIDs (uuid5 of the model description's content)
GUID_NAMESPACE = uuid.UUID("5b0f3a52-3c1e-4d8e-9a57-6f1d2a7c9e40")


class BuildError(Exception):
    """The FMU cannot be built here (the message says why)."""


def _interface_of_script(script=SCRIPT):
    """What the slave tells the build (units, enumeration types, ModelStructure dependencies): the
    ``model_interface()`` of an instance of the script's class, or nothing."""
    spec = importlib.util.spec_from_file_location(f"_iface_{script.stem}", script)
    mod = importlib.util.module_from_spec(spec)
    sys.path.insert(0, str(ROOT))
    try:
        spec.loader.exec_module(mod)
        from pythonfmu import Fmi2Slave
        classes = [c for c in vars(mod).values() if isinstance(c, type) and issubclass(c, Fmi2Slave)
                   and c.__module__ == mod.__name__]
        inst = classes[-1](instance_name="interface", resources=str(script.parent))
    finally:
        sys.path.remove(str(ROOT))
    f = getattr(inst, "model_interface", None)
    return f() if f else {}


def _sub_after(root, tag, after):
    """A new child ``tag`` of root placed after the last of the children named in ``after`` (FMI order)."""
    el = ET.Element(tag)
    idx = 0
    for i, ch in enumerate(root):
        if ch.tag in after:
            idx = i + 1
    root.insert(idx, el)
    return el


def model_guid(root) -> str:
    """The GUID from the model description's content: uuid5 of the XML without its guid and
    generationDateAndTime, so that the same model description always has the same GUID."""
    r = copy.deepcopy(root)
    r.set("guid", "")
    r.attrib.pop("generationDateAndTime", None)
    for el in r.iter():  # the content, not its layout
        if el.text is not None and not el.text.strip():
            el.text = None
        if el.tail is not None and not el.tail.strip():
            el.tail = None
    return "{" + str(uuid.uuid5(GUID_NAMESPACE, ET.tostring(r, "unicode"))) + "}"


def postprocess(xml_bytes: bytes, interface: dict) -> bytes:
    """pythonfmu's model description -> the FMU's: generationTool naming hbm-core, UnitDefinitions and a
    unit on every Real, TypeDefinitions of the Enumerations, ModelStructure dependencies (Outputs and
    InitialUnknowns), and a GUID from the content."""
    from hbm_core import __version__
    units = interface.get("units", {})
    root = ET.fromstring(xml_bytes)
    # the binary is the project's own; pythonfmu wrote the model description
    root.set("generationTool", f"hbm-core {__version__} (model description by {root.get('generationTool')})")
    for el in root.iter():  # drop the pretty-printing whitespace before printing again
        if el.text is not None and not el.text.strip():
            el.text = None
        if el.tail is not None and not el.tail.strip():
            el.tail = None
    order = ("ModelExchange", "CoSimulation")
    if units:
        ud = _sub_after(root, "UnitDefinitions", order)
        for name, exps in UNIT_DEFS.items():
            u = ET.SubElement(ud, "Unit", {"name": name})
            ET.SubElement(u, "BaseUnit", exps)
    enums = interface.get("enumerations", {})
    if enums:
        td = _sub_after(root, "TypeDefinitions", order + ("UnitDefinitions",))
        for name, items in enums.items():
            st = ET.SubElement(td, "SimpleType", {"name": name})
            en = ET.SubElement(st, "Enumeration")
            for value, (item, desc) in enumerate(items, start=1):
                ET.SubElement(en, "Item", {"name": item, "value": str(value), "description": desc})
    # (the Integer twins of the Enumerations, for masters that ignore Enumerations, are variables of the
    # slave with their own value references: no aliases, one start value each)
    index_of = {}
    for i, sv in enumerate(root.find("ModelVariables")):
        index_of[sv.get("name")] = i + 1
        real = sv.find("Real")
        if real is not None and sv.get("name") in units:
            real.set("unit", units[sv.get("name")])
    if "SOURCE_DATE_EPOCH" in os.environ:  # reproducible builds
        t = datetime.datetime.fromtimestamp(int(os.environ["SOURCE_DATE_EPOCH"]), datetime.timezone.utc)
        root.set("generationDateAndTime", t.isoformat(timespec="seconds").replace("+00:00", "Z"))

    def deps(names):
        return " ".join(str(i) for i in sorted(index_of[n] for n in names))
    ms = root.find("ModelStructure")
    out_deps = interface.get("output_dependencies", {})
    outputs = ms.find("Outputs")
    if outputs is not None:
        for u in outputs:
            name = root.find("ModelVariables")[int(u.get("index")) - 1].get("name")
            if name in out_deps:
                u.set("dependencies", deps(out_deps[name]))
    init_deps = interface.get("initial_dependencies", {})
    calc = [sv.get("name") for sv in root.find("ModelVariables")
            if (sv.get("initial") in ("calculated", "approx") and sv.get("causality") == "output")
            or sv.get("causality") == "calculatedParameter"]
    if calc:
        iu = ET.SubElement(ms, "InitialUnknowns")
        for name in calc:  # in index order, as FMI 2.0 asks
            attrs = {"index": str(index_of[name])}
            if name in init_deps:
                attrs["dependencies"] = deps(init_deps[name])
            ET.SubElement(iu, "Unknown", attrs)
    root.set("guid", model_guid(root))
    return minidom.parseString(ET.tostring(root, "utf-8")).toprettyxml(indent="  ", encoding="UTF-8")


# ------------------------------------------------------------------------------------------ binary
#: the binding as built at install (fmu_src/install_binding.py: build_ext), beside this file
BINARY_GLOB = "_hgp_binding.*"
#: the C compiler's flags: optimised, NDEBUG, stripped, no path of this machine in the binary, and no
#: libpython, no RUNPATH: the binary finds a Python at run time (pyapi.h, binding.c)
CFLAGS = ["-shared", "-fPIC", "-O2", "-std=c11", "-D_GNU_SOURCE", "-DNDEBUG", "-fvisibility=hidden", "-Wall",
          "-Wno-unused-parameter", "-s", "-Wl,--build-id=none"]


def compile_binary(out, cc: str | None = None) -> Path:
    """Compile binding.c into out (a shared library exporting the FMI 2.0 functions, the same for
    every FMU and every CPython >= 3.10)."""
    if platform.system() != "Linux" or platform.machine() not in ("x86_64", "AMD64"):
        raise BuildError(f"the FMU's binary is built for linux64 only (this is {platform.system()} "
                         f"{platform.machine()})")
    cc = cc or os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if not cc:
        raise BuildError("no C compiler found (cc or gcc; or set CC) to build the FMU's binary, and no binary "
                         "built at install; reinstall the project (pip install -e .) where a compiler exists")
    out = Path(out)
    part = out.with_name(out.name + ".part")
    # compiled in this folder with relative paths: no path of this machine ends up in the binary
    cmd = [*cc.split(), *CFLAGS, "-I.", "binding.c", "-o", str(part.resolve()), "-ldl", "-lpthread", "-lm"]
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=HERE)
    if r.returncode != 0:
        raise BuildError(f"compiling the FMU's binary failed ({' '.join(cmd)}):\n{r.stderr}")
    os.replace(part, out)
    return out


#: the Windows binary, cross-compiled from the same source with mingw-w64 (at install when it is there;
#: a DLL under the file name setuptools gives the extension)
WIN64_GLOB = "_hgp_binding_win64.*"
MINGW = "x86_64-w64-mingw32-gcc"


def compile_win64(out) -> Path:
    """Cross-compile binding.c into a win64 DLL (mingw-w64): it needs only KERNEL32 and msvcrt, and finds
    the python3X.dll of a CPython >= 3.10 at run time."""
    cc = shutil.which(MINGW)
    if not cc:
        raise BuildError(f"no {MINGW} (Debian: apt-get install mingw-w64) to build binaries/win64")
    out = Path(out)
    part = out.with_name(out.name + ".part")
    cmd = [cc, "-shared", "-O2", "-std=c11", "-DNDEBUG", "-Wall", "-Wno-unused-parameter", "-s", "-static-libgcc",
           "-I.", "binding.c", "-o", str(part.resolve())]
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=HERE)
    if r.returncode != 0:
        raise BuildError(f"cross-compiling the FMU's win64 binary failed ({' '.join(cmd)}):\n{r.stderr}")
    os.replace(part, out)
    return out


def win64_binary(tmp: Path):
    """The win64 binary built at install, else cross-compiled now, else None (no mingw-w64 here)."""
    found = sorted(HERE.glob(WIN64_GLOB), key=lambda p: p.stat().st_mtime)
    f = found[-1] if found else HERE / "(none)"
    newest_src = max((HERE / n).stat().st_mtime for n in ("binding.c", "pyapi.h", "fmi2.h", "platform.h"))
    if f.exists() and (f.stat().st_mtime >= newest_src or not shutil.which(MINGW)):
        return f
    return compile_win64(tmp / "hgp_binding.dll") if shutil.which(MINGW) else None


def installed_binary():
    """The binary built at install, if it is there and not older than its sources."""
    found = sorted(HERE.glob(BINARY_GLOB), key=lambda p: p.stat().st_mtime)
    if not found:
        return None
    newest_src = max((HERE / f).stat().st_mtime for f in ("binding.c", "pyapi.h", "fmi2.h", "platform.h"))
    return found[-1] if found[-1].stat().st_mtime >= newest_src else None


def binary(tmp: Path) -> Path:
    """The FMU's binary: the one built at install (no compiler needed), else compiled now."""
    b = installed_binary()
    if b is not None:
        return b
    stale = sorted(HERE.glob(BINARY_GLOB))
    if stale and not (os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")):
        return stale[-1]  # older than binding.c, but nothing here can build a newer one
    return compile_binary(tmp / "hgp_binding.so")


def _sources_digest(bundled: dict, packages) -> str:
    """The digest the runtime checks its per-user copy of the packages against (runtime.sources_digest
    over the same files: the packages' sources and data, no __pycache__, no dot files)."""
    from .runtime import sources_digest
    items = []
    for name, data in bundled.items():
        rel = name[len("resources/"):]
        parts = rel.split("/")
        if parts[0] in packages and not any(x == "__pycache__" or x.startswith(".") for x in parts[1:]):
            items.append((rel, data))
    return sources_digest(items)


def _digest(files: dict) -> str:
    h = hashlib.sha256()
    for name in sorted(files):
        h.update(name.encode() + b"\0" + hashlib.sha256(files[name]).digest())
    return h.hexdigest()


_PREBUILD = """
import importlib.util, json, sys
spec = importlib.util.spec_from_file_location("hgp_prebuild_runtime", sys.argv[1] + "/hgp_runtime.py")
m = importlib.util.module_from_spec(spec)
spec.loader.exec_module(m)
folder, tag = m.prebuild(sys.argv[1], sys.argv[2])
print("HGP-PREBUILD " + json.dumps({"folder": folder, "tag": tag}))
"""


_TAG = """
import importlib.util, json, sys
spec = importlib.util.spec_from_file_location("hgp_tag_runtime", sys.argv[1])
m = importlib.util.module_from_spec(spec)
spec.loader.exec_module(m)
print("HGP-TAG " + json.dumps(m.kernel_tag()))
"""


def _kernel_tag(python=None):
    """runtime.kernel_tag() of this Python, or of the interpreter ``python`` (a child process): what the
    compiled kernels depend on; None without numba (or where that interpreter cannot say)."""
    if python is not None:
        try:
            r = subprocess.run([python, "-c", _TAG, str(RUNTIME)], capture_output=True, text=True, timeout=120,
                               env=_clean_env())
        except (OSError, subprocess.TimeoutExpired):
            return None
        line = [ln for ln in r.stdout.splitlines() if ln.startswith("HGP-TAG ")]
        return json.loads(line[0].split(" ", 1)[1]) if r.returncode == 0 and line else None
    spec = importlib.util.spec_from_file_location("hgp_build_runtime", RUNTIME)
    m = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(m)
    try:
        return m.kernel_tag()
    except ImportError:
        return None


def _clean_env():
    # the kernels are compiled as the FMU will import them: no PYTHON* or NUMBA_* settings of this process
    return {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "NUMBA_"))}


#: the CPython versions an FMU ships kernels for, besides the build's (binding.c accepts >= 3.10)
KERNEL_VERSIONS = ("3.10", "3.11", "3.12", "3.13")


def kernel_pythons(explicit=(), discover=True):
    """The other interpreters to compile kernels with: ``explicit`` (build-fmu --python), then, with
    ``discover``, pyenv's CPython 3.10-3.13 (``$PYENV_ROOT`` or ~/.pyenv) where numba, numpy and scipy
    import. One per Python version, none of the build's own. Returns (list of (path, tag), notes): a note
    per interpreter passed over, with the reason."""
    own = _kernel_tag()
    seen = {own["python"]} if own else {f"{sys.version_info[0]}.{sys.version_info[1]}"}
    found, notes = [], []
    cands = [(p, True, None) for p in explicit]
    if discover:
        root = os.environ.get("PYENV_ROOT") or os.path.join(os.path.expanduser("~"), ".pyenv")
        vers = os.path.join(root, "versions")
        for v in sorted(os.listdir(vers)) if os.path.isdir(vers) else []:
            minor = ".".join(v.split(".")[:2])
            if minor in KERNEL_VERSIONS and minor not in seen:
                cands.append((os.path.join(vers, v, "bin", "python3"), False, minor))
    for path, asked, minor in cands:
        if not asked and minor in seen:
            continue    # a --python of this minor has its kernels already: pyenv's is not a candidate
        if not os.path.isfile(path):
            if asked:
                raise BuildError(f"--python {path}: no such file")
            continue
        tag = _kernel_tag(path)
        if tag is None:
            why = f"{path}: numba, numpy or scipy does not import there"
            if asked:
                raise BuildError(f"--python {why} (install them with {path} -m pip install numba scipy)")
            notes.append(why)
        elif tag["python"] not in KERNEL_VERSIONS:
            if asked:
                raise BuildError(f"--python {path} is Python {tag['python']}: the FMU runs on CPython "
                                 f"{KERNEL_VERSIONS[0]}-{KERNEL_VERSIONS[-1]}")
        elif tag["python"] in seen:
            if asked:
                notes.append(f"{path}: Python {tag['python']} has its kernels already")
        else:
            seen.add(tag["python"])
            found.append((path, tag))
    return found, notes


def _compile_kernels(stage: Path, packages, digest: str, python=None, tag=None) -> tuple:
    """Compile the bundle's numba kernels once, in a fresh process of this Python (or of ``python``, whose
    ``tag`` is known), exactly as the FMU will import them (runtime.prebuild); returns ({zip name: bytes} of
    the compiled cache, the kernel tag). The same bundle built again on this machine takes them from the
    build's kernel cache (kernelcache.py)."""
    from . import kernelcache
    tag = _kernel_tag() if python is None else tag
    hit = kernelcache.load(digest, tag)
    if hit is not None:
        return hit
    cache = stage.parent / ("kernel_cache" if python is None else f"kernel_cache_{tag['python']}")
    r = subprocess.run([python or sys.executable, "-c", _PREBUILD, str(stage), str(cache)], capture_output=True,
                       text=True, env=_clean_env())
    line = [ln for ln in r.stdout.splitlines() if ln.startswith("HGP-PREBUILD ")]
    if r.returncode != 0 or not line:
        raise BuildError(f"compiling the FMU's numerical kernels failed:\n{r.stderr[-3000:]}")
    info = json.loads(line[0].split(" ", 1)[1])
    folder = Path(info["folder"])
    files = {}
    for pkg in packages:
        for f in sorted((folder / pkg).rglob("__pycache__/*")):
            if f.suffix in (".nbi", ".nbc", ".pyc"):
                files[f"resources/{f.relative_to(folder).as_posix()}"] = f.read_bytes()
    if info["tag"] == tag:
        kernelcache.store(digest, tag, files)
    return files, info["tag"]


# ------------------------------------------------------------------------------------------- build
def copy_package(pkg: str, dest: Path) -> Path:
    """A clean copy of the package ``pkg`` (a folder beside the repository root) into ``dest``, as the FMU
    bundles it in resources/: no caches, compiled files or dot files, nothing BUNDLE_IGNORE leaves out."""
    return Path(shutil.copytree(ROOT / pkg, Path(dest) / pkg, ignore=shutil.ignore_patterns(
        "__pycache__", "*.nbi", "*.nbc", ".*", "*.so", *BUNDLE_IGNORE.get(pkg, ()))))


def build_fmu(script: Path, dest: str | os.PathLike, packages=(), key: str | None = None, warm_up: str | None = None,
              documentation=None, validate: bool = True, quiet: bool = False, pythons=(), resource_files=None):
    """Build the FMU of a pythonfmu slave script with the project's binary: pythonfmu's model description
    post-processed (see :func:`postprocess`), the binding (built at install) copied, ``packages``
    (folders beside the repository root) and pythonfmu bundled in resources/, their numba kernels
    compiled and shipped (with ``warm_up``) for this Python and for each of ``pythons`` (``[(path, kernel
    tag)]``, :func:`kernel_pythons`), ``documentation(xml_bytes, interface)`` -> the HTML of
    documentation/index.html; ``resource_files``: {name: bytes}, data files of resources/ (pythonfmu's instance
    that writes the model description sees them in its resources folder, as the FMU's instances do). Returns
    (path, problems of fmpy's validation)."""
    from pythonfmu.builder import FmuBuilder
    script = Path(script)
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    interface = _interface_of_script(script)
    with tempfile.TemporaryDirectory(prefix="hgp_build_") as tmp:
        tmp = Path(tmp)
        project = [copy_package(pkg, tmp) for pkg in packages]   # what pythonfmu bundles in resources/
        for name, data in (resource_files or {}).items():
            (tmp / "resource_files").mkdir(exist_ok=True)
            (tmp / "resource_files" / name).write_bytes(data)
            project.append(tmp / "resource_files" / name)
        # pythonfmu's builder bundles its own *.py files as resources/pythonfmu: imported as this build's
        # private copy too, so that the FMU needs only numpy and scipy (and numba) where it runs
        packages = tuple(packages) + ("pythonfmu",)
        saved_path = list(sys.path)
        try:
            raw = FmuBuilder.build_FMU(script, dest=tmp, project_files=project,
                                       canGetAndSetFMUstate=True, canSerializeFMUstate=True)
        finally:  # pythonfmu 0.7 inserts the script's folder into sys.path on every build (it tests a
            sys.path[:] = saved_path  # Path against the str entries, so it never finds it there)
        with zipfile.ZipFile(raw) as zin:
            items = [(it, zin.read(it.filename)) for it in zin.infolist()]
        xml = postprocess(dict((it.filename, d) for it, d in items)["modelDescription.xml"], interface)
        root = ET.fromstring(xml)
        guid = root.get("guid")
        model_id = root.find("CoSimulation").get("modelIdentifier")
        runtime_src = RUNTIME.read_bytes()
        bundled = {it.filename: d for it, d in items
                   if any(it.filename.startswith(f"resources/{p}/") for p in packages)
                   or it.filename == f"resources/{script.name}"}
        bundled["resources/hgp_runtime.py"] = runtime_src
        manifest = {"key": key or model_id, "digest": _digest(bundled), "packages": list(packages),
                    "slave_module": script.stem, "slave_class": model_id, "guid": guid, "warm_up": warm_up,
                    "no_numba_cost": ("40-70x slower (measured by benchmarks/bench_no_numba.py: time steps ~65x, an HBM "
                                      "start, init = hbm, ~40x: about a minute instead of 1.5 s)"), "sources": _sources_digest(bundled, packages)}
        kernels = {}
        if warm_up:  # the resources as the FMU will have them, to compile the kernels in
            stage = tmp / "stage" / "resources"
            for name, data in bundled.items():
                f = stage / name[len("resources/"):]
                f.parent.mkdir(parents=True, exist_ok=True)
                f.write_bytes(data)
            (stage / "hgp_runtime.json").write_text(json.dumps(manifest), encoding="utf-8")
            kernels, tag = _compile_kernels(stage, packages, manifest["digest"])
            tags = [tag] if tag else []
            for py, ptag in pythons:   # numba's cache files name their Python (.py312.nbi): they sit side by side
                files, got = _compile_kernels(stage, packages, manifest["digest"], python=py, tag=ptag)
                kernels.update(f for f in files.items() if not f[0].endswith(".pyc"))
                tags.append(got)
            manifest["kernels"] = tags   # every kernel tag the FMU ships compiled kernels for
        # what the binary reads before Python runs: the GUID, and the Python that built the FMU (the third
        # choice of binding.c, used only if it still exists and passes the check there)
        binding_txt = f"guid={guid}\npython={os.path.abspath(sys.executable)}\n"
        so = binary(tmp)
        dll = win64_binary(tmp)
        out = dest / f"{model_id}.fmu"
        # atomic (hbm_core.common.atomic): a temporary file of this process, removed on any failure (a full
        # disk, Ctrl-C, SIGTERM), errors naming the FMU; two builds into one folder never share it
        _write_fmu(out, items, xml, so, dll, model_id, runtime_src, manifest, binding_txt, kernels, documentation,
                   interface)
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


def _write_fmu(out, items, xml, so, dll, model_id, runtime_src, manifest, binding_txt, kernels, documentation,
               interface):
    """The FMU's zip, written atomically to ``out``; every entry with FILE_MODE or DIR_MODE."""
    from hbm_core.common.atomic import atomic_open
    from .archive import zip_entry
    with atomic_open(out, "wb") as fh, zipfile.ZipFile(fh, "w", zipfile.ZIP_DEFLATED) as zout:
        def put(name, data):
            zout.writestr(zip_entry(name), data)
        for item, data in items:
            if item.filename.startswith("binaries/") or item.filename.startswith("documentation/"):
                continue  # pythonfmu's binaries: replaced by ours
            if item.filename == "modelDescription.xml":
                data = xml
            put(item.filename, data)
        put(f"binaries/linux64/{model_id}.so", Path(so).read_bytes())
        if dll is not None:
            put(f"binaries/win64/{model_id}.dll", Path(dll).read_bytes())
        put("resources/hgp_runtime.py", runtime_src)
        put("resources/hgp_runtime.json", json.dumps(manifest, indent=1) + "\n")
        put("resources/hgp_binding.txt", binding_txt)
        for name, data in kernels.items():
            put(name, data)
        if documentation is not None:
            put("documentation/index.html", documentation(xml, interface))


def build(dest: str | os.PathLike = "dist", validate: bool = True, quiet: bool = False, ssp: bool = False,
          pythons=(), discover: bool = True, starts=()):
    """Build, post-process and validate HypoidGearPair.fmu (and, with ``ssp``, HypoidGearPair.ssp beside
    it: the FMU with a parameter set that starts it on the HBM orbit); returns (path, problems).

    The numba kernels are compiled and shipped for this Python and for each other CPython 3.10-3.13 in
    ``pythons`` and, with ``discover``, in pyenv, that has numba (:func:`kernel_pythons`): the first use
    under one of them loads them instead of compiling for a minute.

    ``starts``: ``NAME=VALUE`` texts (build-fmu --start): the FMU's start values of those parameters and
    inputs, checked as its set calls check them and by starting it there (a ParameterError names what is
    wrong); the model description, the documentation and the slave's own defaults all have them, so a
    master that sets nothing (FMUChecker) runs the FMU as configured."""
    from hbm_core import __version__
    from .fmudoc import render
    files = None
    if starts:
        from .slave import BUILD_STARTS, VARIABLES, check_starts
        from .variables import start_values
        given = start_values(VARIABLES, starts)
        files = {BUILD_STARTS: (json.dumps(given, indent=1) + "\n").encode()}
        with tempfile.TemporaryDirectory(prefix="hgp_starts_") as res:
            Path(res, BUILD_STARTS).write_bytes(files[BUILD_STARTS])
            check_starts(res)
    others, notes = kernel_pythons(pythons, discover)
    if not quiet:
        for py, tag in others:
            print(f"kernels also for Python {tag['python']} ({py})")
        for n in notes:
            print(f"no kernels for {n}")
    out, problems = build_fmu(SCRIPT, dest, PACKAGES, key=f"{PACKAGES[0]}-{__version__}",
                              warm_up="fmu_src.cosim:warm_up", documentation=render, validate=validate,
                              quiet=quiet, pythons=others, resource_files=files)
    if starts and not quiet:
        print("start values: " + ", ".join(f"{k} = {v}" for k, v in given.items()))
    if ssp:
        from .ssp import write_hbm_ssp
        path = write_hbm_ssp(out, Path(dest) / f"{out.stem}.ssp")
        if not quiet:
            print(f"built {path.resolve()} (SSP 1.0: the FMU and the parameter set hbm_start.ssv)")
    return out, problems


def add_build_options(ap):
    """build-fmu's and build_fmu.py's options: the interpreters the kernels are compiled with, the start values."""
    ap.add_argument("--python", action="append", default=[], metavar="PY",
                    help="also ship the numerical kernels compiled for this CPython 3.10-3.13 interpreter (with "
                         "numba, numpy and scipy; repeatable); pyenv's are found without it")
    ap.add_argument("--no-discover", action="store_true",
                    help="do not look for pyenv's CPython 3.10-3.13 with numba (default: look, and ship kernels "
                         "for each found)")
    ap.add_argument("--start", action="append", default=[], metavar="NAME=VALUE",
                    help="the FMU's start value of a parameter or input (repeatable), e.g. --start units=physical "
                         "--start coupling=flanges --start init=hbm: a master that sets nothing runs it so; checked "
                         "as the FMU checks it, and by starting the FMU at the build (default: the FMU's own)")


def build_speed_source(dest: str | os.PathLike, validate: bool = True, quiet: bool = True):
    """SpeedSource.fmu (fmu_src/speed_source.py, a shaft-speed ramp) with the project's binary: the
    other half of the driveline example (docs/driveline.md)."""
    return build_fmu(HERE / "speed_source.py", dest, validate=validate, quiet=quiet)


def main(argv=None):
    ap = argparse.ArgumentParser(prog="build_fmu.py", description="Build dist/HypoidGearPair.fmu (model description "
                                 "by pythonfmu, the project's FMI 2.0 binary compiled with the system C compiler) "
                                 "with hbm_core bundled, post-process and validate it with fmpy.")
    ap.add_argument("--out", default="dist", help="destination folder (default dist)")
    ap.add_argument("--no-validate", action="store_true", help="skip fmpy's validation")
    ap.add_argument("--ssp", action="store_true", help="also write HypoidGearPair.ssp (SSP 1.0: the FMU and a "
                    "parameter set that starts it on the HBM orbit, in physical units)")
    add_build_options(ap)
    ap.add_argument("-q", "--quiet", action="store_true")
    a = ap.parse_args(argv)
    try:
        _, problems = build(a.out, not a.no_validate, a.quiet, ssp=a.ssp, pythons=a.python,
                            discover=not a.no_discover, starts=a.start)
    except ValueError as exc:   # hbm_core.ParameterError (a bad --start): one line
        print(f"build_fmu.py: error: {exc}", file=sys.stderr)
        return 2
    except BuildError as exc:
        print(f"build_fmu.py: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # a full disk, a folder that cannot be written: one line naming the file
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"build_fmu.py: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 2
    return 1 if problems else 0
