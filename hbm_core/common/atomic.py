"""Atomic file output: write to a temporary file in the same folder, then rename.

The temporary file is ``.<name>.<pid>.<random>.tmp``. A process killed mid-write (SIGKILL, power
loss) leaves it behind; the next write into that folder removes every such file whose process no
longer runs (:func:`remove_stale`), so stale files never accumulate and a concurrent writer's file
is never touched. The final file gets the mode a plain ``open()`` would give (0666 minus the
umask), not mkstemp's 0600. Errors name the file being written, never the temporary one.
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import secrets

_TMP = re.compile(r"^\..+\.(\d+)\.[0-9a-f]{8}\.tmp$")


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # EPERM: it exists, owned by someone else
        return True
    return True


def remove_stale(folder) -> list:
    """Remove the temporary files of writers that no longer run from ``folder``; returns their names."""
    removed = []
    try:
        names = os.listdir(folder)
    except OSError:
        return removed
    for name in names:
        m = _TMP.match(name)
        if m and not _alive(int(m.group(1))):
            with contextlib.suppress(OSError):
                os.unlink(os.path.join(folder, name))
                removed.append(name)
    return removed


def _named(exc: OSError, path: str) -> OSError:
    """The same error, naming the destination (a failed write() names no file at all)."""
    if exc.filename == path:
        return exc
    new = OSError(exc.errno, exc.strerror or str(exc), path)
    new.__cause__ = exc
    return new


@contextlib.contextmanager
def atomic_open(path, mode="w", **kw):
    """Open a temporary sibling of ``path``; on success it replaces ``path``.

    An exception (or KeyboardInterrupt) inside the block removes the temporary
    file, so ``path`` is either the old file or the complete new one.
    """
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    try:
        os.makedirs(folder, exist_ok=True)
    except OSError as exc:
        raise _named(exc, path) from None
    if os.path.isdir(path):
        raise OSError(errno.EISDIR, "is a directory", path)
    remove_stale(folder)
    tmp = os.path.join(folder, f".{os.path.basename(path)}.{os.getpid()}.{secrets.token_hex(4)}.tmp")
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)  # the kernel applies the umask
    except OSError as exc:
        raise _named(exc, path) from None
    try:
        with os.fdopen(fd, mode, **kw) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(exc, OSError):
            raise _named(exc, path) from None
        raise


def write_text(path, text: str) -> None:
    with atomic_open(path, "w", encoding="utf-8", newline="\n") as fh:
        fh.write(text)


def write_bytes(path, data: bytes) -> None:
    with atomic_open(path, "wb") as fh:
        fh.write(data)
