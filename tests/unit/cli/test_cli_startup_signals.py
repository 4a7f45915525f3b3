"""Ctrl-C or SIGTERM while the command is still importing its modules (numpy, scipy, the parser: a
second or more on a cold machine) ends it like one during its work: one line on stderr and exit 130
or 143, no traceback, no silent exit. The signal is sent by the child itself at the first import of
argparse, which only the command's own modules import, so the test needs no timing."""

import signal
import sys

import pytest

import procs

CHILD = """
import builtins, os, signal, sys
real = builtins.__import__
def imp(name, *a, **k):
    if name == "argparse" and "argparse" not in sys.modules:
        os.kill(os.getpid(), signal.{sig})
    return real(name, *a, **k)
builtins.__import__ = imp
from hbm_core.cli import main
sys.exit(main(["--version"]))
"""


@pytest.mark.parametrize("sig, code, line", [("SIGINT", 130, "hbm-core: interrupted"),
                                             ("SIGTERM", 143, "hbm-core: terminated (SIGTERM)")])
def test_a_signal_during_the_start_up_imports_is_one_line_and_its_exit_code(sig, code, line):
    r = procs.run([sys.executable, "-c", CHILD.format(sig=sig)], timeout=120)
    assert r.returncode == code, (r.returncode, r.stderr[-2000:])
    assert r.stderr.strip() == line, r.stderr[-2000:]
    assert "hbm-core 0" not in r.stdout   # the command did not run on
