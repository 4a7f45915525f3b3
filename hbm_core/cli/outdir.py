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
    if os.path.islink(path) and not os.path.exists(path):
        raise ParameterError("--out", path, f"is a dangling symbolic link (to {os.readlink(path)}, which does not "
                                            "exist)")
    missing = []                       # the folders this command creates, outermost first
    p = os.path.abspath(path)
    while not os.path.lexists(p) and p != os.path.dirname(p):
        missing.insert(0, p)
        p = os.path.dirname(p)
    try:
        os.makedirs(path, exist_ok=True)
    except OSError as exc:
        raise ParameterError("--out", path, f"cannot be created ({exc.strerror})") from None
    _made[:] = missing
    if not os.access(path, os.W_OK | os.X_OK):
        raise ParameterError("--out", path, "must be a writable folder")
    _lock_out(path)
    for folder in (path, os.path.join(path, "curves")):
        remove_stale(folder)


#: what _prepare_out created for this command (folders, outermost first, then the lock file): removed again
#: when the command is refused (exit 2), so that bad arguments leave nothing behind
_made = []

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
    lock = os.path.join(path, LOCK_NAME)
    existed = os.path.lexists(lock)
    fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o666)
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
    if not existed:
        _made.append(lock)


def _unlock_out():
    global _out_lock
    if _out_lock is not None:
        os.close(_out_lock)
        _out_lock = None


def _discard_out():
    """The command was refused (bad arguments or parameters: exit 2 with a UserError or ParameterError):
    remove what _prepare_out created, the lock file and the
    folders, if nothing else was written there (a refusal after some output keeps it)."""
    for p in reversed(_made):
        try:
            if os.path.isdir(p) and not os.path.islink(p):
                os.rmdir(p)            # only if empty
            else:
                os.unlink(p)
        except OSError:
            break                      # not empty (or gone): keep it and everything around it
    _made.clear()


def _discard_if_unused():
    """After a failed write or an interruption: what _prepare_out created goes again when nothing else was
    written there (the folder holds only the lock file); a folder with any output is kept as it is."""
    lock = next((p for p in _made if os.path.basename(p) == LOCK_NAME), None)
    if lock is None:
        _made.clear()
        return
    try:
        if os.listdir(os.path.dirname(lock)) != [LOCK_NAME]:
            _made.clear()
            return
    except OSError:
        return
    _unlock_out()
    _discard_out()
