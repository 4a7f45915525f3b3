"""The binary's choice of a Python (fmu_src/binding.c, check_candidate): a candidate named by
HBM_CORE_PYTHON is run once and judged before its interpreter is started in the host process. A
candidate that hangs, floods its output, or names a home without a standard library must be passed over
in bounded time, without taking the host process down, and the Warning must say why and which Python
runs instead; a real Python whose folder has non-ASCII characters, or whose output ends its lines with
"\\r\\n" (a Windows python.exe), must be used.

Every case runs in the C master (tests/fmi2_master.c) in a fresh process whose environment is PATH and
what the case sets; the bound on each is the process's own time-out."""

import os
import sys

import numpy as np
import pytest

from fmu_helpers import run_c


def _script(path, text):
    path.write_text("#!/bin/sh\n" + text)
    path.chmod(0o755)
    return str(path)


def _env(tmp_path, **kw):
    env = {"PATH": "/usr/bin:/bin", "HOME": str(tmp_path / "home")}
    env.update({k: str(v) for k, v in kw.items()})
    return env


def _run(vr):
    return ["inst", "g", "setup", 0, "enter", "exit", "run", 5, 0.05, vr["x"], "free"]


def _xs(out):
    return np.array([float(ln.split()[2]) for ln in out if ln.startswith("x ")])


@pytest.fixture(scope="module")
def ref(master, unzipdir, vr, tmp_path_factory):
    """The run on the Python that built the FMU (no HBM_CORE_PYTHON)."""
    rc, out, log, err = run_c(master, unzipdir, _run(vr), env=_env(tmp_path_factory.mktemp("ref")))
    assert rc == 0 and "run ok" in out, err[-3000:]
    return _xs(out)


def _passed_over(log):
    return [m for m in log if " warning " in m and "HBM_CORE_PYTHON = " in m and "is not used" in m]


def test_a_candidate_that_writes_a_byte_now_and_then_is_stopped_at_the_total_time_limit(master, unzipdir, vr, ref,
                                                                                        tmp_path):
    """A byte every second keeps every single read within any per-read limit: the limit is on the whole
    check (HBM_CORE_PYTHON_TIMEOUT = 3 s here), and the Warning says the check timed out."""
    fake = _script(tmp_path / "trickle.sh", "while true; do printf x; sleep 1; done\n")
    rc, out, log, err = run_c(master, unzipdir, _run(vr), env=_env(tmp_path, HBM_CORE_PYTHON=fake,
                                                                   HBM_CORE_PYTHON_TIMEOUT=3), timeout=120)
    assert rc == 0 and "run ok" in out, err[-3000:]
    said = _passed_over(log)
    assert len(said) == 1 and "did not finish within 3 s" in said[0] and "HBM_CORE_PYTHON_TIMEOUT" in said[0], log
    assert np.array_equal(_xs(out), ref)


def test_a_candidate_that_floods_its_output_is_stopped_and_nothing_is_buffered_without_bound(master, unzipdir, vr,
                                                                                            ref, tmp_path):
    fake = _script(tmp_path / "flood.sh", "exec yes aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa\n")
    rc, out, log, err = run_c(master, unzipdir, _run(vr), env=_env(tmp_path, HBM_CORE_PYTHON=fake), timeout=120)
    assert rc == 0 and "run ok" in out, err[-3000:]
    said = _passed_over(log)
    assert len(said) == 1 and "wrote more than 1024 KiB" in said[0], log
    assert np.array_equal(_xs(out), ref)


def test_a_home_without_a_standard_library_is_refused_before_the_interpreter_starts(master, unzipdir, vr, ref,
                                                                                   tmp_path):
    """A check that names a real libpython but a home with no standard library: starting that interpreter
    would end the host process ("Fatal Python error: init_fs_encoding"); the candidate is passed over."""
    import sysconfig
    lib = os.path.join(sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("INSTSONAME"))
    if not os.path.isfile(lib):
        pytest.skip(f"this Python has no shared libpython ({lib})")
    empty = tmp_path / "empty"
    empty.mkdir()
    v = "%d.%d.%d" % sys.version_info[:3]
    fake = _script(tmp_path / "badhome.sh", f"echo version={v}\necho libpython={lib}\necho executable={tmp_path}/x\n"
                   f"echo prefix={empty}\necho home={empty}\necho numpy=2.0\necho scipy=1.0\n")
    rc, out, log, err = run_c(master, unzipdir, _run(vr), env=_env(tmp_path, HBM_CORE_PYTHON=fake), timeout=120)
    assert "Fatal Python error" not in err
    assert rc == 0 and "run ok" in out, err[-3000:]
    said = _passed_over(log)
    assert len(said) == 1 and f"its home {empty} holds no standard library" in said[0], log
    assert np.array_equal(_xs(out), ref)


def _build_venv():
    root = os.path.dirname(os.path.dirname(sys.executable))
    if not os.path.isfile(os.path.join(root, "pyvenv.cfg")):
        pytest.skip(f"the tests do not run in a venv ({sys.executable})")
    return root


def test_a_python_in_a_folder_with_non_ascii_characters_runs_in_a_c_host(master, unzipdir, vr, ref, tmp_path):
    """The C host's locale is C (ASCII): the interpreter is started in UTF-8 mode, so a venv under
    /…/ünï/ is usable (it failed with UnicodeEncodeError('ascii', ...) on its own prefix)."""
    link = tmp_path / "ünï venv"
    os.symlink(_build_venv(), link)
    py = str(link / "bin" / "python")
    rc, out, log, err = run_c(master, unzipdir, _run(vr), env=_env(tmp_path, HBM_CORE_PYTHON=py), timeout=300)
    assert rc == 0 and "run ok" in out, err[-3000:]
    assert any(f"({py}, from HBM_CORE_PYTHON" in m for m in log), log
    assert not _passed_over(log)
    assert np.array_equal(_xs(out), ref)


def test_a_python_whose_lines_end_in_crlf_is_used(master, unzipdir, vr, ref, tmp_path):
    """A Windows python.exe ends its lines with \\r\\n: a '\\r' kept at the end of the libpython path made
    loading it fail; every value the check parses accepts either line ending."""
    py = os.path.join(_build_venv(), "bin", "python")
    fake = _script(tmp_path / "crlf.sh", f'"{py}" "$@" | sed "s/\\$/\\r/"\n')
    rc, out, log, err = run_c(master, unzipdir, _run(vr), env=_env(tmp_path, HBM_CORE_PYTHON=fake), timeout=300)
    assert rc == 0 and "run ok" in out, err[-3000:]
    used = [m for m in log if f"({fake}, from HBM_CORE_PYTHON; libpython " in m]
    assert len(used) == 1 and "\r" not in used[0], log
    assert not _passed_over(log)
    assert np.array_equal(_xs(out), ref)
