"""The output folder: created on demand, and one hbm-core command at a time writes into it (flock)."""

from __future__ import annotations

import os

from ..common.errors import ParameterError


def _prepare_out(path: str):
    """Create the output folder before any computation (a bad --out fails at once, not after the work)
    and remove temporary files that a killed earlier run left there."""
    from ..common.atomic import remove_stale
    if os.path.exists(path) and not os.path.isdir(path):
        raise ParameterError("--out", path, "must be a folder (a file of that name exists)")
    try:
        os.makedirs(path, exist_ok=True)
    except OSError as exc:
        raise ParameterError("--out", path, f"cannot be created ({exc.strerror})") from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise ParameterError("--out", path, "must be a writable folder")
    _lock_out(path)
    for folder in (path, os.path.join(path, "curves")):
        remove_stale(folder)


#: the lock on this command's output folder (an open file; released when the command ends or the process dies)
_out_lock = None


LOCK_NAME = ".hbm-core.lock"


def _lock_out(path: str):
    """Only one hbm-core command writes into a folder at a time: two at once mixed their files (one run's
    summary beside the other's branch.json) or lost one silently. flock is released by the kernel when the
    process ends, also on SIGKILL, so no stale lock can block a later run."""
    global _out_lock
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX: no lock
        return
    _unlock_out()
    fd = os.open(os.path.join(path, LOCK_NAME), os.O_RDWR | os.O_CREAT, 0o666)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        pid = os.read(fd, 32).decode(errors="replace").strip()
        os.close(fd)
        raise ParameterError("--out", path, "is in use by another hbm-core command" + (f" (pid {pid})" if pid else "")
                             + ": wait for it to finish or choose another folder") from None
    os.ftruncate(fd, 0)
    os.write(fd, str(os.getpid()).encode())
    _out_lock = fd


def _unlock_out():
    global _out_lock
    if _out_lock is not None:
        os.close(_out_lock)
        _out_lock = None
