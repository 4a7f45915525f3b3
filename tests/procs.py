"""Child processes of the suite: every read has a deadline, and every child is killed with its own children.

Why: a test read the first line of a child and, when it was not the expected one (a
first-use compile warning on a cold cache), called ``pr.stderr.read()`` on a child that stepped for
ever; pytest blocked for good and the child leaked. Here:

* :class:`Child` starts a command in a session (and process group) of its own; threads read its stdout
  and stderr as they arrive, so a test waits for the output (the state) it needs with a deadline and
  never blocks on a pipe; leaving the ``with`` block kills the whole group, also when the test failed.
* :func:`run` is ``subprocess.run(capture_output=True, text=True, timeout=...)`` on top of it: on a
  timeout the whole group is killed (``subprocess.run`` kills only the child, and a grandchild that
  holds the pipes open, such as the FMU build of ``hbm-core run`` or a command under ``bash -c``, ran on).
* :data:`GROUPS` holds the groups started here; conftest.py fails the session if a process of one of
  them, or a child of pytest, is still alive at its end, and kills them all if pytest is terminated
  (SIGTERM, SIGHUP); a child dies with pytest also when pytest is killed (PR_SET_PDEATHSIG).
"""

from __future__ import annotations

import functools
import os
import signal
import subprocess
import sys
import threading
import time

#: process-group ids (= pids, as each child leads its own session) of the children started here and
#: not yet closed (a closed child's group was killed and its leader reaped)
GROUPS: set[int] = set()


try:
    import ctypes
    _prctl = ctypes.CDLL(None, use_errno=True).prctl   # resolved here, not in the forked child
except (OSError, AttributeError):  # pragma: no cover - not Linux
    _prctl = None
_PR_SET_PDEATHSIG = 1


def _child_setup(parent, sigint_default):
    """In the forked child, before exec: it gets SIGKILL when pytest dies, also by SIGKILL (in a
    session of its own it would miss a signal sent to pytest's process group, as `timeout` sends)."""
    if _prctl is not None:
        _prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        if os.getppid() != parent:  # pytest died before the prctl
            os._exit(1)
    if sigint_default:
        # A child inherits an ignored SIGINT (any shell's background job ignores it), and Python then
        # never raises KeyboardInterrupt: give the child the default disposition, as a terminal would.
        signal.signal(signal.SIGINT, signal.SIG_DFL)


def kill_all_groups(signum=None, frame=None):
    """Kill every group started here; installed by conftest.py for SIGTERM and SIGHUP to pytest (then
    pytest dies of the signal as it would have), so that the children's own children die too."""
    for pgid in list(GROUPS):
        kill_group(pgid)
    if signum is not None:
        signal.signal(signum, signal.SIG_DFL)
        os.kill(os.getpid(), signum)


def kill_group(pgid: int):
    try:
        os.killpg(pgid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass


class ChildFailed(AssertionError):
    pass


class Child:
    """``cmd`` in its own session, stdout and stderr (a pipe, or a pseudo-terminal with
    ``stderr_pty=True``, as a user's terminal) collected by reader threads.

    ``sigint_default``: the child starts with SIGINT's default disposition (for the Ctrl-C tests).
    Other keywords go to :class:`subprocess.Popen` (``env``, ``cwd``, ...).
    """

    def __init__(self, cmd, *, stderr_pty=False, sigint_default=False, **kw):
        self.cmd = [str(c) for c in cmd]
        self._buf = {"out": bytearray(), "err": bytearray()}
        self._eof = {"out": False, "err": False}
        self._cond = threading.Condition()
        slave = None
        if stderr_pty:
            import pty
            master, slave = pty.openpty()
        try:
            self.proc = subprocess.Popen(self.cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                         stderr=slave if stderr_pty else subprocess.PIPE, start_new_session=True,
                                         preexec_fn=functools.partial(_child_setup, os.getpid(), sigint_default),
                                         **kw)
        except BaseException:
            if stderr_pty:
                os.close(master)
                os.close(slave)
            raise
        GROUPS.add(self.proc.pid)
        if stderr_pty:
            os.close(slave)
            err_fd = master
        else:
            err_fd = self.proc.stderr.fileno()
        self._fds = {"out": self.proc.stdout.fileno(), "err": err_fd}
        self._pty = master if stderr_pty else None
        self._threads = [threading.Thread(target=self._pump, args=(k,), daemon=True) for k in ("out", "err")]
        for t in self._threads:
            t.start()

    @property
    def pid(self):
        return self.proc.pid

    def _pump(self, key):
        fd = self._fds[key]
        while True:
            try:
                chunk = os.read(fd, 65536)
            except OSError:  # EIO: the child closed the terminal
                chunk = b""
            with self._cond:
                if chunk:
                    self._buf[key] += chunk
                else:
                    self._eof[key] = True
                self._cond.notify_all()
            if not chunk:
                return

    def text(self, key="out") -> str:
        with self._cond:
            return self._buf[key].decode("utf-8", errors="replace")

    @property
    def out(self):
        return self.text("out")

    @property
    def err(self):
        return self.text("err")

    def _why(self, what):
        return (f"{what}\ncommand: {' '.join(self.cmd)[:300]}\nexit code: {self.proc.poll()}\n"
                f"stdout (end):\n{self.out[-3000:]}\nstderr (end):\n{self.err[-3000:]}")

    def wait_for(self, pred, key="out", timeout=300.0, what="the expected output"):
        """Wait until ``pred(text so far of stdout or stderr)`` holds; fail (with the output) when the
        deadline passes or the stream ends without it. Returns the text."""
        deadline = time.monotonic() + timeout
        with self._cond:
            while True:
                text = self._buf[key].decode("utf-8", errors="replace")
                if pred(text):
                    return text
                if self._eof[key]:
                    break
                left = deadline - time.monotonic()
                if left <= 0:
                    break
                self._cond.wait(min(left, 1.0))
        raise ChildFailed(self._why(f"{what} did not come within {timeout:g} s"))

    def wait_for_line(self, pred, key="out", timeout=300.0, what=None):
        """Wait for a whole line (any line: warnings before it are skipped) for which pred(line) holds."""
        def has(text):
            return any(pred(ln.strip()) for ln in text.splitlines(keepends=True) if ln.endswith(("\n", "\r")))
        return self.wait_for(has, key, timeout, what or "the line")

    def send_signal(self, sig):
        self.proc.send_signal(sig)

    def finish(self, timeout=300.0):
        """Wait for the child to end and its output to be read (a grandchild may hold the pipes);
        returns (returncode, stdout, stderr). Fails with the output if that takes longer than timeout."""
        deadline = time.monotonic() + timeout
        try:
            self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.close()
            raise ChildFailed(self._why(f"the command did not end within {timeout:g} s (killed)")) from None
        for t in self._threads:
            t.join(max(0.0, deadline - time.monotonic()))
        if any(t.is_alive() for t in self._threads):
            self.close()
            raise ChildFailed(self._why(f"the command ended, but a process it started kept its output open "
                                        f"past {timeout:g} s (killed)"))
        return self.proc.returncode, self.out, self.err

    def close(self):
        """Kill the whole group (the child and what it started), reap the child, close the pipes."""
        kill_group(self.proc.pid)
        try:
            self.proc.kill()
        except OSError:
            pass
        try:
            self.proc.wait(timeout=60)
            # reaped: its pid may be reused, and a group of that number would be someone else's
            GROUPS.discard(self.proc.pid)
        except subprocess.TimeoutExpired:  # pragma: no cover (SIGKILL of a child in D state)
            pass
        for t in self._threads:
            t.join(5.0)
        for f in (self.proc.stdout, self.proc.stderr):
            if f is not None:
                f.close()
        if self._pty is not None:
            os.close(self._pty)
            self._pty = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


def run(cmd, timeout=600.0, text=True, **kw) -> subprocess.CompletedProcess:
    """``subprocess.run(cmd, capture_output=True, text=text, timeout=timeout, **kw)``, but the command and
    everything it starts are killed on the timeout (a failure with the output) and at the end."""
    with Child(cmd, **kw) as c:
        rc, _, _ = c.finish(timeout)
        with c._cond:
            out, err = bytes(c._buf["out"]), bytes(c._buf["err"])
    if text:
        out = out.decode("utf-8", errors="replace").replace("\r\n", "\n").replace("\r", "\n")
        err = err.decode("utf-8", errors="replace").replace("\r\n", "\n").replace("\r", "\n")
    return subprocess.CompletedProcess(c.cmd, rc, out, err)


#: the command line of ``hbm-core`` in this venv (the entry point's module, so no PATH is needed)
HBM_CORE = [sys.executable, "-m", "hbm_core.cli"]


def run_cli(*args, timeout=900.0, **kw) -> subprocess.CompletedProcess:
    """``hbm-core ARGS...`` in a child process (arguments str()-ed), through :func:`run`: the one wrapper of
    the suite for the command as a user runs it (exit code, stdout, stderr)."""
    return run(HBM_CORE + [str(a) for a in args], timeout=timeout, **kw)


def main_err(argv, capsys):
    """hbm-core in this process (``capsys``: pytest's fixture): (exit code, stderr)."""
    from hbm_core.cli import app
    code = app.main([str(a) for a in argv])
    return code, capsys.readouterr().err


def one_line(err):
    """The one non-empty line of ``err`` (a refusal is one line: the test fails otherwise)."""
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    return lines[0]

# ------------------------------------------------------------------------------- session-end check
def _stat(pid):
    """(ppid, pgrp, state, command line) of a live process, or None."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            st = f.read().decode(errors="replace")
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            cmdline = f.read().replace(b"\0", b" ").decode(errors="replace").strip()
    except OSError:
        return None
    fields = st[st.rindex(")") + 2:].split()
    return int(fields[1]), int(fields[2]), fields[0], cmdline


#: children that multiprocessing keeps for the life of the process that started them, by design
_KEPT = ("multiprocessing.resource_tracker", "multiprocessing.forkserver")


def leftovers():
    """Live processes that the suite started and did not end: children of this process and members of
    the groups started by :class:`Child`. Zombies (ended, not yet reaped) do not count."""
    me = os.getpid()
    found = []
    for name in os.listdir("/proc"):
        if not name.isdigit() or int(name) == me:
            continue
        info = _stat(int(name))
        if info is None:
            continue
        ppid, pgrp, state, cmdline = info
        if state in ("Z", "X") or any(k in cmdline for k in _KEPT):
            continue
        pid = int(name)
        # pid == pgrp: a group's leader is our child (ppid == me) while it lives; another process with
        # that pid is a newcomer that reused it after the group was gone
        if ppid == me or (pgrp in GROUPS and pid != pgrp):
            found.append((pid, ppid, cmdline))
    return found
