"""The per-user copy of the FMU's packages (fmu_src/runtime.py: ~/.cache/hbm-core/fmu/<key>, here
HBM_CORE_FMU_CACHE) is checked before use and repaired, never trusted blindly: numba cache files that
cannot be loaded (overwritten, cut short) are replaced by the FMU's own, a source file cut short or a
package folder emptied makes the copy be made again, each said in one Warning, and the run then equals
a run on an intact cache. Several first uses at once against an empty cache all succeed. A full disk
is said in one line.

Each case has its own cache folder, and runs in the C master (a fresh process, environment PATH, HOME
and the cache)."""

import os
import shutil
import threading

import numpy as np
import pytest

from fmu_helpers import run_c


def _cmds(vr):
    """From rest at omega = 0.6, 5 steps (the warm-up at instantiation loads every kernel, those of the HBM
    start too, so a damaged cache file is met whatever the run)."""
    return ["inst", "g", "setr", vr["omega"], 0.6, "setup", 0, "enter", "exit", "run", 5, 0.05, vr["x"], "free"]


def _run(master, unzipdir, vr, cache, home):
    rc, out, log, err = run_c(master, unzipdir, _cmds(vr), env={"PATH": "/usr/bin:/bin", "HOME": str(home),
                                                                "HBM_CORE_FMU_CACHE": str(cache)}, timeout=900)
    assert rc == 0 and "run ok" in out, err[-3000:]
    x = np.array([float(ln.split()[2]) for ln in out if ln.startswith("x ")])
    return x, [m for m in log if " warning " in m]


@pytest.fixture(scope="module")
def ref(master, unzipdir, vr, tmp_path_factory):
    x, warnings = _run(master, unzipdir, vr, tmp_path_factory.mktemp("cache"), tmp_path_factory.mktemp("home"))
    assert not warnings, warnings
    return x


@pytest.fixture
def used_cache(master, unzipdir, vr, tmp_path):
    """A cache folder after one run (the copy and its kernels in place)."""
    cache = tmp_path / "cache"
    _run(master, unzipdir, vr, cache, tmp_path)
    (copy,) = [cache / d for d in os.listdir(cache) if not d.startswith(".")]
    return cache, copy


def _files(copy, suffix):
    return [os.path.join(r, f) for r, _, fs in os.walk(copy) for f in fs if f.endswith(suffix)]


@pytest.mark.parametrize("damage", ["every .nbc cut to 50 bytes", "every .nbi overwritten"])
def test_kernel_cache_files_that_cannot_be_loaded_are_replaced_by_the_fmus_own(master, unzipdir, vr, ref, used_cache,
                                                                             tmp_path, damage):
    cache, copy = used_cache
    for f in _files(copy, ".nbc" if "nbc" in damage else ".nbi"):
        data = open(f, "rb").read()
        with open(f, "wb") as fh:
            fh.write(data[:50] if "nbc" in damage else b"garbage\n")
    x, warnings = _run(master, unzipdir, vr, cache, tmp_path)
    said = [m for m in warnings if "could not be loaded" in m]
    assert len(said) == 1 and str(copy) in said[0] and "the FMU's own" in said[0], warnings
    np.testing.assert_array_equal(x, ref)
    x, warnings = _run(master, unzipdir, vr, cache, tmp_path)   # repaired: the next process says nothing
    assert not warnings, warnings
    np.testing.assert_array_equal(x, ref)


@pytest.mark.parametrize("damage", ["a source cut to 100 bytes", "the pythonfmu folder emptied"])
def test_a_damaged_copy_of_the_packages_is_made_again(master, unzipdir, vr, ref, used_cache, tmp_path, damage):
    cache, copy = used_cache
    if "source" in damage:
        f = copy / "hbm_core" / "model" / "equation.py"
        f.write_bytes(f.read_bytes()[:100])
    else:
        for p in (copy / "pythonfmu").iterdir():
            shutil.rmtree(p) if p.is_dir() else p.unlink()
    x, warnings = _run(master, unzipdir, vr, cache, tmp_path)
    said = [m for m in warnings if "was damaged" in m]
    assert len(said) == 1 and str(copy) in said[0], warnings
    np.testing.assert_array_equal(x, ref)
    assert sorted(d for d in os.listdir(cache) if not d.startswith(".compiled")) == [copy.name]   # nothing left aside


@pytest.mark.slow
def test_concurrent_first_uses_against_an_empty_cache_all_succeed(master, unzipdir, vr, ref, tmp_path):
    """Four processes start the FMU at once on an empty cache folder (one copies while another imports),
    twice over: every run succeeds and equals the reference."""
    for rep in range(2):
        cache = tmp_path / f"cache{rep}"
        results = [None] * 4

        def one(i):
            try:
                results[i] = _run(master, unzipdir, vr, cache, tmp_path)
            except BaseException as exc:   # noqa: BLE001 (reported below, with the others)
                results[i] = exc

        threads = [threading.Thread(target=one, args=(i,)) for i in range(4)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        for r in results:
            assert not isinstance(r, BaseException), r
            np.testing.assert_array_equal(r[0], ref)


def test_a_full_disk_under_the_cache_is_said_in_one_line(monkeypatch, tmp_path):
    """shutil.copytree reports every file it could not copy; the Warning says 'full (No space left on
    device)' in one short line instead of that list."""
    from fmu_src import runtime   # the module itself (in the FMU it runs as resources/hgp_runtime.py)
    errors = [(f"/src/{i}.py", f"/dst/{i}.py", "[Errno 28] No space left on device: '/dst/x.py'") for i in range(200)]
    assert runtime.os_reason(shutil.Error(errors)) == "full (No space left on device)"
    assert runtime.os_reason(OSError(28, "No space left on device")) == "full (No space left on device)"
    assert runtime.os_reason(PermissionError(13, "Permission denied")) == "not writable (Permission denied)"
    monkeypatch.setattr(runtime, "MANIFEST", {"key": "k", "digest": "0" * 40, "packages": ["p"]})
    monkeypatch.setattr(runtime, "cache_root", lambda: str(tmp_path / "cache"))
    monkeypatch.setattr(runtime, "_temp_root", lambda: str(tmp_path / "tmp"))
    monkeypatch.delenv("HBM_CORE_FMU_CACHE", raising=False)
    (tmp_path / "res" / "p").mkdir(parents=True)

    def full(src, dst, *a, **k):
        raise shutil.Error(errors)
    monkeypatch.setattr(runtime.shutil, "copytree", full)
    runtime._setup_log.clear()
    assert runtime._install(str(tmp_path / "res")) == str(tmp_path / "res")
    (status, msg), = runtime._setup_log
    runtime._setup_log.clear()
    assert status == runtime.WARNING and "full (No space left on device)" in msg and len(msg) < 400, msg
    assert "\n" not in msg and "Errno" not in msg
