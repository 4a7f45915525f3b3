"""A first run (empty numba cache) says that the kernels compile once, compiles only what the command
needs, and the next run reuses the cache (no compilation, no notice)."""

import os
import sys

import procs

NOTICE = "compiling the numerical kernels"


def _sweep(out, cache):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    return procs.run([sys.executable, "-m", "hbm_core.cli", "sweep", "--omega-min", "0.6", "--omega-max", "0.6",
                      "--points", "1", "--direction", "up", "--out", str(out)], env=env, timeout=900)


def test_first_run_says_it_compiles_once_and_the_cache_is_reused(tmp_path):
    cache = tmp_path / "numba_cache"
    first = _sweep(tmp_path / "a", cache)
    assert first.returncode == 0, first.stderr
    assert NOTICE in first.stderr and "once" in first.stderr
    # compile only what the command needs: a sweep is time integration, no harmonic-balance kernels
    names = {f for _, _, files in os.walk(cache) for f in files if f.endswith(".nbi")}
    assert any("integrate_kernel" in n for n in names), names
    assert not any("evaluate_kernel" in n or "crossing_kernel" in n for n in names), names
    again = _sweep(tmp_path / "b", cache)
    assert again.returncode == 0, again.stderr
    assert NOTICE not in again.stderr          # loaded from the cache: nothing compiled
    assert again.stdout == first.stdout.replace(str(tmp_path / "a"), str(tmp_path / "b"))


CHECK_NOTICE = """
import contextlib, io, numba
from hbm_core.cli import progress as cli_progress

def fresh():
    return numba.njit(cache=False)(lambda x: x + 1.0)

err = io.StringIO()
with contextlib.redirect_stderr(err):
    with cli_progress._compile_notice(quiet=False) as watch:
        fresh()(1.0)
        fresh()(2.0)
print(err.getvalue().count("compiling the numerical kernels"), watch.count, watch.seconds > 0)
err = io.StringIO()
with contextlib.redirect_stderr(err):
    with cli_progress._compile_notice(quiet=True) as watch:
        fresh()(1.0)
fresh()(1.0)   # outside: nothing is watched any more
print(repr(err.getvalue()), watch.count)
"""


def test_compile_notice_once_and_not_with_quiet():
    """The notice comes with the first compilation only, and not at all with --quiet (real numba compilations
    of throw-away functions, in a child process: they leave dead weak proxies in llvmlite's objects)."""
    r = procs.run([sys.executable, "-c", CHECK_NOTICE], timeout=300)
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines() == ["1 2 True", "'' 1"]
