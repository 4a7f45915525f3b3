"""The build's kernel cache (fmu_src/kernelcache.py) skips an entry it cannot read, whatever the
damage, so that build-fmu compiles as without the cache instead of failing: a flipped byte in a
compressed entry (zlib.error or a CRC mismatch), a truncated zip, and a cache.json of the wrong shape."""

import io
import json
import os
import zipfile

import pytest

from fmu_src import kernelcache

DIGEST, TAG = "d" * 64, {"numba": "0.0", "python": "3.x", "cpu": ["t", "c", "f"]}
FILES = {"resources/hbm_core/__pycache__/k.nbc": os.urandom(2000) + b"\0" * 20000,
         "resources/hbm_core/__pycache__/k.nbi": b"index" * 300}


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("HBM_CORE_BUILD_CACHE", str(tmp_path))
    kernelcache.store(DIGEST, TAG, FILES)
    path = tmp_path / (kernelcache.key(DIGEST, TAG) + ".zip")
    assert kernelcache.load(DIGEST, TAG) == (FILES, TAG)
    return path


def _rewrite(path, meta):
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        z.writestr("cache.json", json.dumps(meta))
        for n, d in FILES.items():
            z.writestr(n, d)
    path.write_bytes(buf.getvalue())


def test_every_flipped_byte_is_skipped_or_harmless(cache):
    """Each byte of the cache zip flipped in turn: load never raises, and returns either nothing or
    exactly the files stored (never damaged bytes). Some flips give zlib.error in the deflate stream,
    others a CRC mismatch or a broken directory."""
    orig = cache.read_bytes()
    kinds = set()
    for i in range(len(orig)):
        data = bytearray(orig)
        data[i] ^= 0xFF
        cache.write_bytes(bytes(data))
        got = kernelcache.load(DIGEST, TAG)
        assert got is None or got == (FILES, TAG), i
        try:
            with zipfile.ZipFile(io.BytesIO(bytes(data))) as z:
                for n in z.namelist():
                    z.read(n)
        except Exception as exc:   # noqa: BLE001 (which errors the flips give)
            kinds.add(type(exc).__name__)
    assert {"error", "BadZipFile"} <= kinds, kinds   # zlib.error is named 'error'


def test_a_truncated_zip_is_skipped(cache):
    cache.write_bytes(cache.read_bytes()[:300])
    assert kernelcache.load(DIGEST, TAG) is None


@pytest.mark.parametrize("meta", [[1, 2], {"digest": DIGEST, "tag": TAG, "files": 5},
                                  {"digest": DIGEST, "tag": TAG, "files": None},
                                  {"digest": DIGEST, "tag": TAG, "files": [1]}, "text", None])
def test_a_cache_json_of_the_wrong_shape_is_skipped(cache, meta):
    _rewrite(cache, meta)
    assert kernelcache.load(DIGEST, TAG) is None
