"""The FMU as an artefact that travels: one binary for every CPython >= 3.10 found at run
time, no path of the build machine in it, two builds that never share code, the kernels compiled at
build, no compiler needed to build, and a portability matrix (another CPython, no numba, the build
venv gone, another HOME, no writable HOME, another OS user, a Python without numpy).

Every cell runs the same small script in the C master (tests/fmi2_master.c) in a fresh process with an
environment of PATH (and what the cell changes) only, and must equal the build venv's run to 1e-12.
The venvs are created once per session (pip installs from its cache)."""

import json
import os
import glob
import shutil
import stat
import subprocess
import sys
import tempfile
import textwrap

import numpy as np
import pytest
from fmpy import extract, read_model_description

from fmu_helpers import run_c

HERE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))   # tests/
ROOT = os.path.dirname(HERE)
PYENV = os.path.expanduser("~/.pyenv/versions")


# ------------------------------------------------------------------------------------------ helpers
def _xs(lines):
    return np.array([[float(a), float(b)] for k, a, b in (ln.split() for ln in lines if ln.startswith("x "))])


def _run(vr, n=20):
    """init = hbm at omega = 0.6, n steps of 0.05 with x after each; zeta read back; free."""
    return ["inst", "g", "seti", vr["init"], vr["init=hbm"], "setr", vr["omega"], 0.6, "setup", 0, "enter", "exit",
            "getr", vr["zeta"], "run", n, 0.05, vr["x"], "free"]


def _run_rest(vr, n=20):
    """As _run, from rest (init = rest): the runs without numba, where an HBM start's detached-branch
    search would integrate in pure Python for ~20 s."""
    return ["inst", "g", "seti", vr["init"], vr["init=rest"], "setr", vr["omega"], 0.6, "setup", 0, "enter", "exit",
            "getr", vr["zeta"], "run", n, 0.05, vr["x"], "free"]


def _run_flanges(vr, n=200):
    """coupling = flanges (units = physical) from rest at the start values: n steps of 0.1 ms (~35 per mesh
    period), x and both shafts' speeds and the gear angle after each."""
    out = ",".join(str(vr[k]) for k in ("x", "pinion_speed_out", "gear_angle", "gear_speed_out"))
    return ["inst", "g", "seti", vr["units"], vr["units=physical"], "seti", vr["coupling"], vr["coupling=flanges"],
            "setup", 0, "enter", "exit", "runv", n, 1e-4, out, "free"]


def _vs(lines):
    return np.array([[float(t) for t in ln.split()[1:]] for ln in lines if ln.startswith("v ")])


def _env(**kw):
    env = {"PATH": "/usr/bin:/bin"}
    env.update({k: str(v) for k, v in kw.items()})
    return env


def _pyenv_python(version):
    found = sorted(glob.glob(os.path.join(PYENV, f"{version}.*", "bin", "python3")))
    if not found:
        pytest.skip(f"no pyenv CPython {version} on this machine ({PYENV})")
    return found[-1]


def _venv(python, dest, packages):
    """A venv of python at dest with packages (pip, from its cache)."""
    if not os.path.exists(os.path.join(dest, "bin", "python")):
        subprocess.run([python, "-m", "venv", dest], check=True, capture_output=True)
        if packages:
            r = subprocess.run([os.path.join(dest, "bin", "pip"), "install", "-q", *packages], capture_output=True,
                               text=True, timeout=900)
            if r.returncode != 0:
                pytest.skip(f"pip cannot install {packages} for {python} here: {r.stderr[-500:]}")
    return os.path.join(dest, "bin", "python")


def _with_build_python(unzipdir, dest, python):
    """A copy of the unzipped FMU whose recorded build Python (resources/hgp_binding.txt) is python:
    what the FMU sees after its build venv was renamed or deleted."""
    shutil.copytree(unzipdir, dest)
    f = os.path.join(dest, "resources", "hgp_binding.txt")
    lines = [ln if not ln.startswith("python=") else f"python={python}" for ln in open(f).read().splitlines()]
    with open(f, "w") as fh:
        fh.write("\n".join(lines) + "\n")
    return str(dest)


def _same(out, ref, zeta=0.03):
    x = _xs(out)
    assert x.shape == ref.shape, out[-5:]
    assert np.array_equal(x[:, 0], ref[:, 0])
    assert np.max(np.abs(x[:, 1] - ref[:, 1])) <= 1e-12
    got = [ln.split() for ln in out if ln.startswith("getr ")]
    assert len(got) == 1 and got[0][1] == "ok" and float(got[0][2]) == zeta, got


# ----------------------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def ref(master, unzipdir, vr, tmp_path_factory):
    """The build venv's run (the Python recorded at build), in a fresh cache folder."""
    rc, out, log, err = run_c(master, unzipdir, _run(vr),
                              env=_env(HBM_CORE_FMU_CACHE=tmp_path_factory.mktemp("refcache")))
    assert rc == 0 and "run ok" in out, err[-3000:]
    assert any("from the Python that built the FMU" in m for m in log), log
    return _xs(out)


@pytest.fixture(scope="module")
def ref_rest(master, unzipdir, vr, tmp_path_factory):
    """The build venv's run from rest (_run_rest), the reference of the cells without numba."""
    rc, out, log, err = run_c(master, unzipdir, _run_rest(vr),
                              env=_env(HBM_CORE_FMU_CACHE=tmp_path_factory.mktemp("refcache_rest")))
    assert rc == 0 and "run ok" in out, err[-3000:]
    return _xs(out)


@pytest.fixture(scope="session")
def venv_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("venvs")


@pytest.fixture(scope="session")
def py312(venv_dir):
    """CPython 3.12 (pyenv) with numpy, scipy and numba."""
    return _venv(_pyenv_python("3.12"), str(venv_dir / "py312"), ["numpy", "scipy", "numba"])


@pytest.fixture(scope="session")
def py312_cache(tmp_path_factory):
    """One cache folder for the 3.12 cells: its kernels compile once."""
    return tmp_path_factory.mktemp("cache312")


@pytest.fixture(scope="session")
def py313_no_numba(venv_dir):
    """CPython 3.13 (pyenv) with numpy and scipy."""
    return _venv(_pyenv_python("3.13"), str(venv_dir / "py313"), ["numpy", "scipy"])


@pytest.fixture(scope="session")
def py310_no_numba(venv_dir):
    """CPython 3.10 (pyenv) with numpy and scipy, without numba."""
    return _venv(_pyenv_python("3.10"), str(venv_dir / "py310"), ["numpy", "scipy"])


# ----------------------------------------------------------------------------------------- the binary
def test_binary_needs_only_libc_and_holds_no_path_of_the_build(unzipdir):
    """No DT_NEEDED on libpython, no RUNPATH/RPATH, stripped, built with NDEBUG, and `strings` finds no
    folder of the build machine (repository, venv, Python prefix, home) in the binary."""
    so = glob.glob(os.path.join(unzipdir, "binaries", "linux64", "*.so"))
    assert len(so) == 1
    dyn = subprocess.run(["readelf", "-d", so[0]], capture_output=True, text=True, check=True).stdout
    needed = {ln.split("[")[1].rstrip("]") for ln in dyn.splitlines() if "(NEEDED)" in ln}
    assert needed <= {"libc.so.6", "ld-linux-x86-64.so.2"}, needed
    assert "RUNPATH" not in dyn and "RPATH" not in dyn
    sections = subprocess.run(["readelf", "-S", so[0]], capture_output=True, text=True, check=True).stdout
    assert ".symtab" not in sections and ".debug" not in sections   # stripped
    dsyms = subprocess.run(["readelf", "--dyn-syms", so[0]], capture_output=True, text=True, check=True).stdout
    assert "__assert_fail" not in dsyms   # NDEBUG
    assert "Py_Initialize" not in dsyms   # libpython is reached through dlsym only
    text = subprocess.run(["strings", "-a", so[0]], capture_output=True, text=True, check=True).stdout
    for folder in {ROOT, sys.prefix, sys.base_prefix, os.path.expanduser("~"), "site-packages", "binding.c"}:
        assert folder not in text, folder
    # the resources name no site folder either; the build's Python is recorded once, as the third choice
    manifest = open(os.path.join(unzipdir, "resources", "hgp_runtime.json")).read()
    assert "site-packages" not in manifest and sys.prefix not in manifest and ROOT not in manifest
    binding = open(os.path.join(unzipdir, "resources", "hgp_binding.txt")).read().splitlines()
    assert sorted(ln.split("=")[0] for ln in binding) == ["guid", "python"]


def test_build_needs_no_compiler(tmp_path):
    """build-fmu with no cc (nor gcc, nor CC) on PATH: it copies the binary built at install."""
    from fmu_src.build import installed_binary
    b = installed_binary()
    if b is None:
        pytest.skip("the binary was not built at install (pip install -e . on a machine with cc builds it)")
    env = {k: v for k, v in os.environ.items() if k not in ("CC",)}
    env.update(PATH=str(tmp_path / "empty-bin"), HBM_CORE_NO_JIT="1")   # (no kernels: this test is the compiler's)
    os.mkdir(tmp_path / "empty-bin")
    assert shutil.which("cc", path=env["PATH"]) is None and shutil.which("gcc", path=env["PATH"]) is None
    r = subprocess.run([sys.executable, "-m", "hbm_core.cli", "build-fmu", "--out", str(tmp_path / "dist")],
                       capture_output=True, text=True, env=env, cwd=tmp_path, timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    d = extract(str(tmp_path / "dist" / "HypoidGearPair.fmu"))
    with open(os.path.join(d, "binaries", "linux64", "HypoidGearPair.so"), "rb") as fh:
        assert fh.read() == b.read_bytes()


WINE = shutil.which("wine64") or ("/usr/lib/wine/wine64" if os.path.exists("/usr/lib/wine/wine64") else None)
MINGW = shutil.which("x86_64-w64-mingw32-gcc")


def test_windows_binary_under_wine_refuses_cleanly_without_a_python(unzipdir, tmp_path):
    """binaries/win64 (cross-compiled with mingw-w64 from the same source) in a Windows C master (the
    same tests/fmi2_master.c) under wine64: no Windows CPython there, so fmi2Instantiate returns NULL with
    the one message that lists what it tried and the fix. (Running the slave on Windows needs a Windows
    CPython with numpy and scipy, which this machine does not have.)"""
    dll = os.path.join(unzipdir, "binaries", "win64", "HypoidGearPair.dll")
    if not os.path.exists(dll):
        pytest.skip("the FMU has no binaries/win64: mingw-w64 is not installed (apt-get install mingw-w64)")
    if not (WINE and MINGW):
        pytest.skip("wine64 or mingw-w64 is not installed (apt-get install mingw-w64 wine64)")
    deps = subprocess.run(["x86_64-w64-mingw32-objdump", "-p", dll], capture_output=True, text=True).stdout
    assert {ln.split(":")[1].strip() for ln in deps.splitlines() if "DLL Name" in ln} <= {"KERNEL32.dll", "msvcrt.dll"}
    text = subprocess.run(["strings", "-a", dll], capture_output=True, text=True, check=True).stdout
    assert ROOT not in text and sys.prefix not in text
    exe = str(tmp_path / "fmi2_master.exe")
    r = subprocess.run([MINGW, "-O2", "-Wall", "-Werror", "-std=c11", f"-I{ROOT}/fmu_src",
                        os.path.join(HERE, "fmi2_master.c"), "-o", exe, "-static"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    md = read_model_description(unzipdir)
    env = {"PATH": "/usr/bin:/bin", "HOME": str(tmp_path), "WINEPREFIX": str(tmp_path / "wine"), "WINEDEBUG": "-all"}
    r = subprocess.run([WINE, exe, "Z:" + str(unzipdir), md.coSimulation.modelIdentifier, md.guid, "inst", "g"],
                       capture_output=True, text=True, env=env, timeout=600)
    out = r.stdout.splitlines()
    log = [ln for ln in r.stderr.splitlines() if ln.startswith("LOG ")]
    assert "inst 0 null" in out, (out, r.stderr[-2000:])
    errors = [m for m in log if " error " in m]
    assert len(errors) == 1 and "no Python to run the FMU's slave was found" in errors[0], log
    assert "python.exe on PATH" in errors[0] and "HBM_CORE_PYTHON=" in errors[0] and "pip install numpy scipy" \
        in errors[0]


# ------------------------------------------------------------------------------------------- matrix
def test_another_cpython_with_numba(master, unzipdir, vr, ref, ref_rest, py312, py312_cache):
    """CPython 3.12 (the FMU was built with 3.11) through HBM_CORE_PYTHON: the same binary loads its
    libpython, the log names it, the kernels compile once for 3.12 and x(t) equals the build venv's.
    The compiling is announced *before* it starts, as the one Warning, with the time it takes and why
    (the shipped kernels are for 3.11); the measured time follows at OK level. Only what the run needs
    compiles: a run from rest compiles the time-stepping kernels, and the first init = hbm run, in a
    second process, the HBM start's (at OK level, no Warning: nothing is announced twice); a third process
    compiles nothing and says it loaded them. (The first test of the session's 3.12 cache folder: test files run in order on one
    worker, --dist loadfile.)"""
    env = _env(HBM_CORE_PYTHON=py312, HBM_CORE_FMU_CACHE=py312_cache)
    rc, out, log, err = run_c(master, unzipdir, _run_rest(vr), env=env)
    assert rc == 0 and "run ok" in out, err[-3000:]
    used = [m for m in log if " logInit fmi2Instantiate: Python 3.12" in m]
    assert len(used) == 1 and "from HBM_CORE_PYTHON" in used[0] and "libpython3.12" in used[0], log
    notice = [i for i, m in enumerate(log) if "compiling the time-stepping kernels now" in m]
    compiled = [i for i, m in enumerate(log) if "compiled the time-stepping kernels once" in m]
    assert len(notice) == 1 and len(compiled) == 1 and notice[0] < compiled[0], log
    n, c = log[notice[0]], log[compiled[0]]
    assert " warning " in n and "Python 3.12" in n and "Python 3.11" in n and "12-60 s" in n, n
    assert " ok " in c and " s (cached in" in c, c
    assert [m for m in log if " warning " in m] == [n], log   # one Warning for one event
    assert not [m for m in log if "start with this numba" in m], log     # from rest: no HBM kernels
    _same(out, ref_rest)
    rc, out, log, err = run_c(master, unzipdir, _run(vr), env=env)
    assert rc == 0 and "run ok" in out, err[-3000:]
    hbm = [m for m in log if "first hbm start with this numba, Python and CPU: compiled" in m]
    assert len(hbm) == 1 and " ok " in hbm[0], log
    assert not [m for m in log if " warning " in m], log
    _same(out, ref)
    rc, out, log, err = run_c(master, unzipdir, _run(vr), env=env)
    assert rc == 0 and "run ok" in out and not [m for m in log if " once" in m or " warning " in m], log
    assert any("loaded the numerical kernels compiled on this machine earlier" in m for m in log), log
    _same(out, ref)


def test_a_venv_without_numba_runs_and_says_what_it_costs(master, unzipdir, vr, ref_rest, py310_no_numba, tmp_path):
    """CPython 3.10 with numpy and scipy only: it runs (plain Python), equal to the build venv's run,
    with a Warning that says how much slower and how to install numba (from rest: without numba an HBM
    start integrates its detached-branch search in Python for ~20 s)."""
    rc, out, log, err = run_c(master, unzipdir, _run_rest(vr), env=_env(HBM_CORE_PYTHON=py310_no_numba,
                                                                        HBM_CORE_FMU_CACHE=tmp_path / "c"))
    assert rc == 0 and "run ok" in out, err[-3000:]
    assert any(" logInit fmi2Instantiate: Python 3.10" in m for m in log), log
    warn = [m for m in log if "numba does not import" in m]
    # the cost as measured by the benchmark it names (time steps ~65x, an HBM start ~40x), not "3-5x"
    assert len(warn) == 1 and " warning " in warn[0] and "40-70x slower" in warn[0], warn
    assert "benchmarks/bench_no_numba.py" in warn[0] and "init = hbm" in warn[0]
    assert f"{py310_no_numba} -m pip install numba" in warn[0]
    _same(out, ref_rest)


def test_cpython_313(master, unzipdir, vr, ref_rest, py313_no_numba, tmp_path):
    """The same binary under CPython 3.13 (numpy and scipy): equal to the build venv's run (from rest,
    as the cell without numba above)."""
    rc, out, log, err = run_c(master, unzipdir, _run_rest(vr), env=_env(HBM_CORE_PYTHON=py313_no_numba,
                                                                        HBM_CORE_FMU_CACHE=tmp_path / "c"))
    assert rc == 0 and "run ok" in out, err[-3000:]
    assert any(" logInit fmi2Instantiate: Python 3.13" in m and "libpython3.13" in m for m in log), log
    _same(out, ref_rest)


@pytest.fixture(scope="module")
def ref_flanges(master, unzipdir, vr, tmp_path_factory):
    """The build venv's run of coupling = flanges (_run_flanges)."""
    rc, out, log, err = run_c(master, unzipdir, _run_flanges(vr),
                              env=_env(HBM_CORE_FMU_CACHE=tmp_path_factory.mktemp("refcache_flanges")))
    assert rc == 0 and "runv ok" in out, err[-3000:]
    v = _vs(out)
    assert v.shape == (200, 5) and np.all(v[:, 2] > 50)   # the rigid body turns (flange ports are 0 in speed mode)
    return v


@pytest.mark.parametrize("cell", ["py312", "py310_no_numba"])
def test_flanges_mode_in_another_cpython(cell, master, unzipdir, vr, ref_flanges, py312_cache, tmp_path, request):
    """coupling = flanges, both flanges' speeds and angles out, under CPython 3.12 with numba (its native flanges
    step compiled there) and 3.10 without (the step in plain Python): equal to the build venv's run to 1e-12, with
    no Error."""
    py = request.getfixturevalue(cell)
    cache = py312_cache if cell == "py312" else tmp_path / "c"
    rc, out, log, err = run_c(master, unzipdir, _run_flanges(vr), env=_env(HBM_CORE_PYTHON=py,
                                                                             HBM_CORE_FMU_CACHE=cache))
    assert rc == 0 and "runv ok" in out, err[-3000:]
    assert any(f" logInit fmi2Instantiate: Python 3.{12 if cell == 'py312' else 10}" in m for m in log), log
    assert not [m for m in log if " error " in m], log
    v = _vs(out)
    ref = ref_flanges
    assert v.shape == ref.shape and np.array_equal(v[:, 0], ref[:, 0])
    assert np.max(np.abs(v[:, 1:] - ref[:, 1:]) / np.maximum(1.0, np.abs(ref[:, 1:]))) <= 1e-12


def test_an_fmu_built_with_the_kernels_of_312_loads_them_there_and_compiles_nothing(master, vr, ref, py312,
                                                                                       tmp_path):
    """build-fmu --python PY312: the FMU ships the kernels of both Pythons (its manifest lists both tags,
    numba's cache files side by side); its first use under 3.12 with a fresh cache folder loads the shipped
    kernels (OK), compiles and announces nothing, logs no Warning, and x(t) equals the build venv's."""
    from hbm_core.cli import main
    assert main(["build-fmu", "--out", str(tmp_path / "dist"), "--python", py312, "--no-discover", "-q"]) == 0
    d = extract(str(tmp_path / "dist" / "HypoidGearPair.fmu"), str(tmp_path / "fmu"))
    tags = json.load(open(os.path.join(d, "resources", "hgp_runtime.json")))["kernels"]
    assert [t["python"] for t in tags] == [f"{sys.version_info[0]}.{sys.version_info[1]}", "3.12"], tags
    assert glob.glob(os.path.join(d, "resources", "hbm_core", "**", "*.py312.nbi"), recursive=True)
    rc, out, log, err = run_c(master, d, _run(vr), env=_env(HBM_CORE_PYTHON=py312, HBM_CORE_FMU_CACHE=tmp_path / "c"))
    assert rc == 0 and "run ok" in out, err[-3000:]
    loaded = [m for m in log if "loaded the numerical kernels compiled at build" in m]
    assert len(loaded) == 1 and " ok " in loaded[0] and "Python 3.12" in loaded[0], log
    assert not [m for m in log if " warning " in m or "compiling the time-stepping kernels now" in m
                or " once" in m], log
    _same(out, ref)


def test_build_fmu_refuses_a_python_it_cannot_compile_with_in_one_line(py313_no_numba, tmp_path, capsys):
    """--python that does not exist, or has no numba: exit 2, one line naming it, before any building."""
    from hbm_core.cli import main
    for py, words in ((str(tmp_path / "nope" / "python3"), "no such file"),
                      (py313_no_numba, "numba, numpy or scipy does not import there")):
        assert main(["build-fmu", "--out", str(tmp_path / "d"), "--python", py, "-q"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and py in err[0] and words in err[0], err
    assert not list((tmp_path / "d").glob("*.fmu"))


def test_a_python_given_covers_its_minor_and_pyenvs_of_it_are_not_tried(py312, tmp_path, monkeypatch):
    """--python of a 3.12 venv with numba: kernels for 3.12 from it; a pyenv 3.12 without numba beside it is
    not a candidate (no "no kernels for" note about a minor that has them), while a pyenv 3.10 without numba
    still gets its note."""
    from fmu_src.build import kernel_pythons
    for v in ("3.12.9", "3.10.4"):
        exe = tmp_path / "versions" / v / "bin" / "python3"
        exe.parent.mkdir(parents=True)
        exe.write_text("#!/bin/sh\nexit 1\n")
        exe.chmod(0o755)
    monkeypatch.setenv("PYENV_ROOT", str(tmp_path))
    found, notes = kernel_pythons([py312], discover=True)
    assert [(p, t["python"]) for p, t in found] == [(py312, "3.12")]
    assert len(notes) == 1 and "3.10.4" in notes[0] and "does not import" in notes[0], notes


def test_the_build_venv_renamed_away_falls_to_python3_on_path(master, unzipdir, vr, ref, py312, py312_cache,
                                                              tmp_path):
    """The Python recorded at build no longer exists: the FMU says so and takes python3 on PATH."""
    d = _with_build_python(unzipdir, tmp_path / "fmu", tmp_path / "renamed-away" / "bin" / "python")
    path = f"{os.path.dirname(py312)}:/usr/bin:/bin"
    rc, out, log, err = run_c(master, d, _run(vr), env=dict(_env(HBM_CORE_FMU_CACHE=py312_cache), PATH=path))
    assert rc == 0 and "run ok" in out, err[-3000:]
    used = [m for m in log if " logInit fmi2Instantiate: Python 3.12" in m]
    assert len(used) == 1 and "from python3 on PATH" in used[0], log
    # the kernels compiled by the test above are loaded: nothing is compiled, and nothing announced
    assert not [m for m in log if "compiling the time-stepping kernels now" in m or " once" in m], log
    _same(out, ref)


def test_another_home_loads_the_shipped_kernels_in_fmpy_and_in_c(master, unzipdir, vr, ref, fmu_path, tmp_path):
    """A fresh HOME (no cache folder set): the C host and an fmpy host copy the bundle into that HOME's
    cache and load the kernels compiled at build (nothing compiles), and both equal the build venv's."""
    home = tmp_path / "home"
    home.mkdir()
    rc, out, log, err = run_c(master, unzipdir, _run(vr), env=_env(HOME=home))
    assert rc == 0 and "run ok" in out, err[-3000:]
    assert any("loaded the numerical kernels compiled at build" in m for m in log), log
    assert not any(" once" in m for m in log), log
    assert any(str(home / ".cache" / "hbm-core" / "fmu") in m for m in log)
    _same(out, ref)
    script = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {HERE!r})
        from fmu_helpers import FmpyScript
        out, logs = FmpyScript({str(unzipdir)!r}).run({[str(c) for c in _run(vr)]!r})
        print("\\n".join(out))
    """)
    home2 = tmp_path / "home2"
    home2.mkdir()
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=900,
                       env={"PATH": os.environ["PATH"], "HOME": str(home2)})
    assert r.returncode == 0, r.stderr[-3000:]
    _same(r.stdout.splitlines(), ref)


def test_no_writable_home_uses_a_temporary_folder_and_says_so_once(master, unzipdir, vr, ref, tmp_path):
    """HOME below a regular file (no folder can be made there, also not by root): the bundle goes to a
    temporary folder, a Warning says so once (two instances), and the run is the build venv's."""
    (tmp_path / "a-file").write_text("")
    tmpdir = tmp_path / "tmp"
    tmpdir.mkdir()
    cmds = _run(vr)[:-1] + ["inst", "h", "free", "@0", "free"]
    rc, out, log, err = run_c(master, unzipdir, cmds, env=_env(HOME=tmp_path / "a-file" / "home", TMPDIR=tmpdir))
    assert rc == 0 and "run ok" in out, err[-3000:]
    said = [m for m in log if "is not writable" in m and "temporary folder" in m]
    assert len(said) == 1 and " warning " in said[0] and str(tmpdir) in said[0], log
    assert os.listdir(tmpdir)
    _same(out, ref)


def test_a_python_without_numpy_is_refused_with_every_candidate_and_the_fix(master, unzipdir, vr, tmp_path):
    """HBM_CORE_PYTHON and python3 on PATH without numpy, the build venv gone: fmi2Instantiate returns
    NULL with one message listing the three candidates, why each was rejected, and the fix."""
    bare = shutil.which("python3", path="/usr/bin:/bin")
    if bare is None or subprocess.run([bare, "-c", "import numpy"], capture_output=True).returncode == 0:
        pytest.skip("no python3 without numpy in /usr/bin:/bin on this machine")
    d = _with_build_python(unzipdir, tmp_path / "fmu", tmp_path / "gone" / "bin" / "python")
    rc, out, log, err = run_c(master, d, ["inst", "g"], env=_env(HBM_CORE_PYTHON=bare))
    assert out[:1] == ["inst 0 null"], out
    errors = [m for m in log if " error " in m]
    assert len(errors) == 1, log
    m = errors[0]
    assert "(1) HBM_CORE_PYTHON" in m and "(2) the Python that built the FMU" in m and "(3) python3 on PATH" in m
    assert "cannot import numpy" in m and "not an executable file" in m
    assert "HBM_CORE_PYTHON=" in m and "pip install numpy scipy numba" in m


@pytest.fixture(scope="module")
def shared_dir():
    """A folder another OS user can read (pytest's tmp folders are 0700): removed at the end."""
    d = tempfile.mkdtemp(prefix="hbm-core-portable-", dir="/tmp")
    os.chmod(d, 0o755)
    yield d
    shutil.rmtree(d, ignore_errors=True)


def test_another_os_user(master, unzipdir, vr, ref, shared_dir):
    """User nobody (no home, no access to root's files): the FMU, the master and a venv of the system's
    CPython 3.11 with numpy, scipy and numba in a folder it can read; it runs in a temporary cache
    folder, says so, and equals the build venv's run."""
    if os.geteuid() != 0 or shutil.which("runuser") is None:
        pytest.skip("needs root and runuser to run as another user")
    system = shutil.which("python3", path="/usr/bin")
    if system is None:
        pytest.skip("no /usr/bin/python3")
    py = _venv(system, os.path.join(shared_dir, "venv"), ["numpy", "scipy", "numba"])
    d = shutil.copytree(unzipdir, os.path.join(shared_dir, "fmu"))
    exe = shutil.copy(master, os.path.join(shared_dir, "master"))
    for root, dirs, files in os.walk(shared_dir):
        for n in dirs + files:
            p = os.path.join(root, n)
            if not os.path.islink(p):
                os.chmod(p, os.stat(p).st_mode | stat.S_IRGRP | stat.S_IROTH |
                         (stat.S_IXGRP | stat.S_IXOTH if os.stat(p).st_mode & stat.S_IXUSR else 0))
    md = read_model_description(d)
    r = subprocess.run(["runuser", "-u", "nobody", "--", "env", "-i", "PATH=/usr/bin:/bin", "HOME=/nonexistent",
                        f"HBM_CORE_PYTHON={py}", exe, d, md.coSimulation.modelIdentifier, md.guid,
                        *map(str, _run(vr))], capture_output=True, text=True, timeout=900)
    out = r.stdout.splitlines()
    log = [ln for ln in r.stderr.splitlines() if ln.startswith("LOG ")]
    assert r.returncode == 0 and "run ok" in out, r.stderr[-3000:]
    assert any(" logInit fmi2Instantiate: Python 3.11" in m and py in m for m in log), log
    assert any("temporary folder" in m for m in log), log
    _same(out, ref)


# ----------------------------------------------------------------------------------------- two builds
@pytest.fixture(scope="module")
def other_build(tmp_path_factory):
    """A second FMU built from a clone whose default damping ratio is 0.05 (not 0.03), without shipped
    kernels (these tests run without numba, so that nothing compiles)."""
    clone = tmp_path_factory.mktemp("clone")
    shutil.copytree(os.path.join(ROOT, "hbm_core"), clone / "hbm_core", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(os.path.join(ROOT, "fmu_src"), clone / "fmu_src", ignore=shutil.ignore_patterns("__pycache__"))
    params = clone / "hbm_core" / "model" / "params.py"
    text = params.read_text()
    assert text.count("zeta: float = 0.03") == 1
    params.write_text(text.replace("zeta: float = 0.03", "zeta: float = 0.05"))
    env = dict(os.environ, HBM_CORE_NO_JIT="1")
    code = "import sys; sys.path.insert(0, '.'); from fmu_src.build import build; build('dist', quiet=True)"
    r = subprocess.run([sys.executable, "-c", code], cwd=clone, env=env, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    return extract(str(clone / "dist" / "HypoidGearPair.fmu"))


@pytest.fixture(scope="module")
def alone(master, unzipdir, other_build, vr, tmp_path_factory):
    """Each build's run alone in the C master (no numba: nothing compiles)."""
    env = _env(HBM_CORE_NO_JIT=1, HBM_CORE_FMU_CACHE=tmp_path_factory.mktemp("cache-alone"))
    res = {}
    for name, d in (("a", unzipdir), ("b", other_build)):
        rc, out, log, err = run_c(master, d, _run_rest(vr), env=env)
        assert rc == 0 and "run ok" in out, err[-3000:]
        res[name] = _xs(out)
    assert not np.allclose(res["a"][:, 1], res["b"][:, 1])   # zeta matters in this run
    return res


def test_two_builds_in_one_c_host_each_run_their_own_code(master, unzipdir, other_build, vr, alone, tmp_path):
    """Two FMUs of different builds in one C process: each reads back its own zeta and equals its own
    run alone to 1e-12 (the second once silently ran the first one's hbm_core)."""
    md_b = read_model_description(other_build)
    assert md_b.guid != read_model_description(unzipdir).guid
    both = _run_rest(vr)[:-1] + ["fmu", other_build, md_b.coSimulation.modelIdentifier, md_b.guid] + _run_rest(vr)
    rc, out, log, err = run_c(master, unzipdir, both, env=_env(HBM_CORE_NO_JIT=1, HBM_CORE_FMU_CACHE=tmp_path))
    assert rc == 0 and out.count("run ok") == 2, err[-3000:]
    k = out.index("fmu ok")
    _same(out[:k], alone["a"], zeta=0.03)
    _same(out[k:], alone["b"], zeta=0.05)
    private = [m for m in log if "private to this build" in m]
    assert len(private) == 2 and private[0] != private[1]


def test_two_builds_in_fmpy_with_the_hosts_own_hbm_core(unzipdir, other_build, vr, alone, tmp_path):
    """An fmpy host that imported its own hbm_core (zeta 0.03 by default) loads the build with zeta 0.05,
    then the build with 0.03: each reads back its own zeta and equals its C run alone, and the host's
    hbm_core stays the host's."""
    env = dict(os.environ, HBM_CORE_NO_JIT="1", HBM_CORE_FMU_CACHE=str(tmp_path))
    script = textwrap.dedent(f"""
        import json, sys
        sys.path.insert(0, {HERE!r})
        import hbm_core
        from fmu_helpers import FmpyScript
        res = {{}}
        for name, d in (("b", {str(other_build)!r}), ("a", {str(unzipdir)!r})):
            res[name] = FmpyScript(d).run({[str(c) for c in _run_rest(vr)]!r})[0]
        res["host"] = [hbm_core.__file__, hbm_core.baseline().zeta, sys.modules["hbm_core"] is hbm_core]
        print(json.dumps(res))
    """)
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=900, env=env,
                       cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    res = json.loads(r.stdout.splitlines()[-1])
    assert res["host"] == [os.path.join(ROOT, "hbm_core", "__init__.py"), 0.03, True]
    _same(res["a"], alone["a"], zeta=0.03)
    _same(res["b"], alone["b"], zeta=0.05)
