"""Shared fixtures, each made once per session: the baseline branch, the FMU (built, unzipped), its value
references, the C master (tests/fmi2_master.c compiled) and the CLI runner; the suite leaves the checkout as
it found it (checked at the end of the session).

The quick loop is ``pytest -m "not slow"``. A test is slow when it is in tests/e2e/ (whole commands, the
README, the docs build, the studies, a bare machine) or tests/fmu/ (FMU builds, hosts, portability), when it
needs the built FMU (the fixtures in FMU_FIXTURES), or when it carries ``@pytest.mark.slow`` itself (a long
physics check); ``pytest_collection_modifyitems`` below applies the rule."""

import subprocess
from pathlib import Path

import pytest

import hbm_core as hc

ROOT = Path(__file__).resolve().parents[1]


def _checkout_status():
    """``git status --porcelain`` of the checkout (untracked files included, ignored ones not), or None
    outside a git checkout."""
    try:
        r = subprocess.run(["git", "status", "--porcelain", "--untracked-files=all"], cwd=ROOT,
                           capture_output=True, text=True, timeout=120)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return set(r.stdout.splitlines()) if r.returncode == 0 else None


@pytest.fixture(scope="session", autouse=True)
def checkout_left_as_found():
    """Tests write only into temporary folders: a file the suite created or changed in the checkout (an
    output folder of a relative --out, a lock file) fails the session's teardown, naming it."""
    before = _checkout_status()
    yield
    after = _checkout_status()
    if before is not None and after is not None:
        changed = sorted(after - before)
        assert not changed, f"the test suite changed the checkout {ROOT}: {changed}"


@pytest.fixture(scope="session", autouse=True)
def build_cache(tmp_path_factory):
    """The FMU builds of the session (and of the processes it starts) share one kernel cache in a temporary
    folder (fmu_src/kernelcache.py): the first build compiles the kernels, the others reuse them; the
    user's own ~/.cache is not touched."""
    import os
    old = os.environ.get("HBM_CORE_BUILD_CACHE")
    if os.environ.get("PYTEST_XDIST_WORKER"):
        # the suite's workers (pytest-xdist, pyproject.toml's addopts) share it: the folder above each
        # worker's basetemp is the run's; the cache writes each zip atomically, so two workers that
        # compile at once leave one good copy
        path = tmp_path_factory.getbasetemp().parent / "build_cache"
        path.mkdir(exist_ok=True)
    else:
        path = tmp_path_factory.mktemp("build_cache")
    os.environ["HBM_CORE_BUILD_CACHE"] = str(path)
    yield path
    if old is None:
        os.environ.pop("HBM_CORE_BUILD_CACHE", None)
    else:
        os.environ["HBM_CORE_BUILD_CACHE"] = old


@pytest.fixture(scope="session")
def baseline_params():
    return hc.baseline()


@pytest.fixture(scope="session")
def baseline_branch(baseline_params):
    br = hc.frequency_response(baseline_params, 0.2, 2.5)
    assert br.success, br.message
    return br


@pytest.fixture(scope="session")
def fmu_path(tmp_path_factory, build_cache):
    from fmu_src.build import build
    import contextlib
    import os
    lock = contextlib.nullcontext()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        # one worker builds at a time: the first compiles the kernels and stores them in the shared cache, the
        # others take them from there, so every worker's FMU ships the same kernel bytes as the cache holds
        # (two compiles of the same sources need not be byte-identical)
        import fcntl

        @contextlib.contextmanager
        def _held(path):
            with open(path, "a") as fh:
                fcntl.flock(fh, fcntl.LOCK_EX)
                try:
                    yield
                finally:
                    fcntl.flock(fh, fcntl.LOCK_UN)
        lock = _held(build_cache.parent / "fmu_build.lock")
    with lock:
        path, problems = build(tmp_path_factory.mktemp("dist"), validate=True, quiet=True)
        _keep_cache_entry(path, build_cache, tmp_path_factory.mktemp("fmu_path_cache"))
    assert problems == []
    return str(path)


#: a kernel cache holding only the session FMU's entry (fmu_path_cache), for the test that builds it again:
#: the shared cache keeps its 8 newest entries (fmu_src/kernelcache.py), and the suite's other builds (other
#: sources, other Pythons) may push this one out before that test runs
FMU_PATH_CACHE = []


def _keep_cache_entry(fmu, cache, dest):
    import json
    import shutil
    import zipfile
    from fmu_src import kernelcache
    with zipfile.ZipFile(fmu) as z:
        manifest = json.loads(z.read("resources/hgp_runtime.json"))
    name = kernelcache.key(manifest["digest"], manifest["kernels"][0]) + ".zip"
    if (cache / name).is_file():
        shutil.copy2(cache / name, dest / name)
        FMU_PATH_CACHE.append(dest)


@pytest.fixture(scope="session")
def fmu_path_cache(fmu_path):
    """A kernel cache folder holding exactly the entry the session FMU's kernels came from."""
    if not FMU_PATH_CACHE:
        pytest.fail("the session FMU's kernels are not in the build's kernel cache")
    return FMU_PATH_CACHE[0]


@pytest.fixture(scope="session")
def unzipdir(fmu_path):
    from fmpy import extract
    return extract(fmu_path)


@pytest.fixture(scope="session")
def vr(unzipdir):
    """Value reference of every FMU variable by name (and "init=hbm" style keys for Enumeration items)."""
    from fmpy import read_model_description
    from fmu_helpers import vr_of
    return vr_of(read_model_description(unzipdir))


@pytest.fixture(scope="session")
def master(tmp_path_factory):
    """The C master (tests/fmi2_master.c), compiled once for the session."""
    from fmu_helpers import c_master
    return c_master(str(tmp_path_factory.mktemp("master")))


@pytest.fixture(scope="session")
def cli():
    """``cli(*args, timeout=900, **kw)``: hbm-core in a child process (procs.run_cli)."""
    import procs
    return procs.run_cli


#: the fixtures that build the FMU: a test using any of them is slow
FMU_FIXTURES = {"fmu_path", "unzipdir", "vr", "master"}
#: the folders whose tests are all slow (relative to tests/)
SLOW_FOLDERS = ("e2e", "fmu")


def pytest_collection_modifyitems(config, items):
    here = Path(__file__).resolve().parent
    for item in items:
        try:
            top = Path(str(item.fspath)).resolve().relative_to(here).parts[0]
        except ValueError:
            continue
        if top in SLOW_FOLDERS or FMU_FIXTURES.intersection(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.slow)


def pytest_configure(config):
    # a terminated pytest (CI's time limit, a closed terminal) takes the children's groups with it
    import signal
    import procs
    for sig in (signal.SIGTERM, signal.SIGHUP):
        if signal.getsignal(sig) == signal.SIG_DFL:
            signal.signal(sig, procs.kill_all_groups)
    # Hypothesis keeps its example database and constants cache in .hypothesis/ of the working folder, the
    # checkout: the suite writes only into temporary folders (each process its own, removed at exit)
    try:
        import atexit
        import shutil
        import tempfile
        from hypothesis.configuration import set_hypothesis_home_dir
    except ImportError:
        return
    home = tempfile.mkdtemp(prefix="hbm-core-hypothesis-")
    set_hypothesis_home_dir(home)
    atexit.register(shutil.rmtree, home, True)


@pytest.fixture(scope="session", autouse=True)
def no_process_left_behind():
    """At the end of the session no child of pytest and no process that a test started
    (tests/procs.py) is still alive; any that is, is named and killed, and the session fails."""
    yield
    import os
    import signal
    import time
    import procs
    left = procs.leftovers()
    deadline = time.monotonic() + 10.0   # a child that was just killed may not have been reaped yet
    while left and time.monotonic() < deadline:
        time.sleep(0.2)
        left = procs.leftovers()
    for pid, _, _ in left:
        try:
            os.kill(pid, signal.SIGKILL)
        except OSError:
            pass
    assert not left, "processes left behind by the suite (now killed):\n" + "\n".join(
        f"  pid {pid} (parent {ppid}): {cmd[:200]}" for pid, ppid, cmd in left)
