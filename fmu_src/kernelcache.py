"""The build's cache of compiled kernels: the numba cache files that runtime.prebuild compiles for a bundle,
kept per (bundle digest, kernel tag) so that building the same sources again on this machine ships the same
files without compiling them again (a build compiles for ~20 s; the kernels are the same bytes because the
bundle's sources get a fixed mtime, runtime.SOURCE_MTIME).

Where: ``$HBM_CORE_BUILD_CACHE``, else ``$XDG_CACHE_HOME/hbm_core/fmu-kernels`` (``~/.cache/...``);
``HBM_CORE_BUILD_CACHE=off`` turns it off. One zip per key, written atomically; the newest ``KEEP`` stay.
A cache that cannot be read or written is skipped (the build compiles, as without it).
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import zipfile

from hbm_core.common.atomic import write_bytes

KEEP = 8


def folder():
    """The cache folder, or None when turned off."""
    env = os.environ.get("HBM_CORE_BUILD_CACHE")
    if env is not None and env.strip().lower() in ("", "0", "off", "no", "false"):
        return None
    if env:
        return env
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "hbm_core", "fmu-kernels")


def key(digest: str, tag) -> str:
    return hashlib.sha256((digest + "\0" + json.dumps(tag, sort_keys=True)).encode()).hexdigest()[:32]


def load(digest: str, tag):
    """({zip name: bytes}, tag) of an earlier build of this bundle for this tag, or None."""
    root = folder()
    if root is None or tag is None:
        return None
    path = os.path.join(root, key(digest, tag) + ".zip")
    try:
        with zipfile.ZipFile(path) as z:
            meta = json.loads(z.read("cache.json"))
            names = meta.get("files") if isinstance(meta, dict) else None
            if (meta.get("digest") if isinstance(meta, dict) else None) != digest or meta.get("tag") != tag \
                    or not isinstance(names, list) or not all(isinstance(n, str) for n in names):
                return None
            files = {n: z.read(n) for n in names}   # each entry's CRC is checked as it is read
        os.utime(path)   # recently used: kept by the pruning below
        return files, tag
    except Exception:   # noqa: BLE001
        # whatever a damaged zip raises (zlib.error, BadZipFile on a CRC mismatch, NotImplementedError for
        # a "version" or "compression" byte flipped, KeyError, ...): a cache that cannot be read is skipped
        return None


def store(digest: str, tag, files: dict) -> None:
    """Keep ``files`` for (digest, tag); prune to the KEEP newest. Errors are ignored."""
    root = folder()
    if root is None or tag is None or not files:
        return
    try:
        os.makedirs(root, exist_ok=True)
        buf = io.BytesIO()
        with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("cache.json", json.dumps({"digest": digest, "tag": tag, "files": list(files)}))
            for n in files:   # in the build's order: the FMU lists them the same way
                z.writestr(n, files[n])
        write_bytes(os.path.join(root, key(digest, tag) + ".zip"), buf.getvalue())   # atomic, umask's modes
        entries = sorted((e for e in os.scandir(root) if e.name.endswith(".zip") and len(e.name) == 36),
                         key=lambda e: e.stat().st_mtime, reverse=True)
        for e in entries[KEEP:]:
            os.unlink(e.path)
    except OSError:
        pass
