"""Ctrl-C inside the command's process is an interruption (exit 130, one line), wherever it lands: in a ctypes
callback, or re-raised by numba as SystemError."""

from __future__ import annotations

import os
import signal

import pytest

from hbm_core.cli import app as cli

from procs import main_err, one_line


def test_a_ctrl_c_swallowed_in_a_ctypes_callback_still_ends_the_command(monkeypatch, capsys, tmp_path):
    """Seen with SIGTERM during numba's compilation (found by the SIGTERM test, tests/e2e/test_interruption.py,
    once it no longer slept): the handler's exception, raised inside one of llvmlite's ctypes callbacks, was printed
    as "Exception ignored on calling ctypes callback function" with a traceback and dropped, and the
    command exited 0. Now it exits 130 with its one line."""
    import ctypes
    callback = ctypes.CFUNCTYPE(None)(lambda: os.kill(os.getpid(), signal.SIGINT))  # the handler raises in it

    def frf(args):
        callback()
        return 0
    monkeypatch.setattr(cli, "cmd_frf", frf)
    code, err = main_err(["frf", "--out", tmp_path / "o", "-q"], capsys)
    assert code == 130
    assert one_line(err) == "hbm-core: interrupted"


def test_ctrl_c_reported_by_numba_as_system_error_is_an_interruption(monkeypatch, capsys):
    """A Ctrl-C that lands in numba's boxing of a returned array surfaces as SystemError caused by
    KeyboardInterrupt (seen in the test above): the CLI still exits 130, other SystemErrors propagate."""
    from hbm_core.cli import app as cli

    def numba_style(*_):
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as e:
            raise SystemError("CPUDispatcher(...) returned a result with an exception set") from e

    monkeypatch.setattr(cli, "cmd_frf", numba_style)
    assert cli.main(["frf", "--out", "unused"]) == 130
    assert capsys.readouterr().err.strip() == "hbm-core: interrupted"

    def other(*_):
        raise SystemError("something else")

    monkeypatch.setattr(cli, "cmd_frf", other)
    with pytest.raises(SystemError):
        cli.main(["frf", "--out", "unused"])
