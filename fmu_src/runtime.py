"""The Python half of the FMU's binary (bundled as resources/hgp_runtime.py; fmu_src/binding.c calls it).

It hosts a pythonfmu ``Fmi2Slave`` and knows nothing of the model:

* where the slave's packages come from: each bundled package (hbm_core, pythonfmu, ...) is copied
  once into a stable, content-addressed folder per user (``~/.cache/hbm-core/fmu/<key>-<digest>``, or
  ``$HBM_CORE_FMU_CACHE``, or a temporary folder when neither is writable), where numba's cache lives
  beside the sources. The FMU ships the kernels compiled at build (resources/<package>/__pycache__);
  on another numba, Python or CPU they are compiled once, with a Warning saying so.
* isolation (two builds never share code): the packages are imported under names unique to the bundle's content
  (``hbm_core_<digest>``, by a finder on sys.meta_path), and their absolute imports of each other
  (``from hbm_core.x import y``) are mapped to those names by their own ``__builtins__.__import__``:
  two builds in one process, or a host that imported another hbm_core, never share a module, and the
  sources are bundled as they are.
* the generic FMI 2.0 rules on variables: unknown value references, wrong types, setting an output or
  calculated parameter, setting a fixed parameter after initialisation: fmi2Error with a message.
* the FMU state (an opaque Python object; serialized with a header that identifies this FMU, so that
  bytes that are not ours are refused with a message).
* how an exception becomes a status and a log message (:func:`describe_exception`): the slave raises
  exceptions with an ``fmi_status`` attribute for user errors; Ctrl-C in a Python host is reported
  as an interruption.
"""

import json
import os
import shutil
import sys
import tempfile
import time
import traceback

_HERE = os.path.dirname(os.path.abspath(__file__))
_MANIFEST = os.path.join(_HERE, "hgp_runtime.json")  # written by fmu_src/build.py into the FMU's resources
MANIFEST = {}
if os.path.exists(_MANIFEST):  # (absent in the source tree, where this file is only read by the build)
    with open(_MANIFEST, encoding="utf-8") as _fh:
        MANIFEST = json.load(_fh)

_STATE_MAGIC = b"HGP-FMU-STATE\n"
_MAX_STATE = 64 << 20

ERROR, DISCARD, WARNING, OK = 3, 2, 1, 0
_CATEGORY = {WARNING: "logStatusWarning", DISCARD: "logStatusDiscard", ERROR: "logStatusError"}


class _Msg:
    """A log message (the shape of pythonfmu's LogMsg)."""
    __slots__ = ("status", "category", "msg")

    def __init__(self, status, category, msg):
        self.status, self.category, self.msg = status, category, printable(msg)


class Failure(Exception):
    """A generic FMI rule was broken by the caller (fmi2Error)."""
    fmi_status = ERROR


def printable(text) -> str:
    """Text the host's logger can take (UTF-8): a path decoded with surrogateescape (a non-ASCII HOME in
    the binary's ASCII interpreter) becomes its UTF-8 text again, not "(unprintable log message)"."""
    text = str(text)
    try:
        text.encode("utf-8")
        return text
    except UnicodeEncodeError:
        return text.encode("utf-8", "surrogateescape").decode("utf-8", "replace")


# ------------------------------------------------------------------------------------- packages
_setup_log = []     # messages of the one-time setup, given to the first instance
_ready = False
_slave_mod = None

#: the modification time given to every bundled .py file where it is installed (and at the build's
#: compilation): numba's cache and .pyc files key on a source's mtime and size, so the kernels compiled
#: at build stay valid in a copy made at any time
SOURCE_MTIME = 1577836800


def cache_root():
    env = os.environ.get("HBM_CORE_FMU_CACHE")
    if env:
        return env
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "hbm-core", "fmu")


def _temp_root():
    uid = os.getuid() if hasattr(os, "getuid") else os.getpid()
    return os.path.join(tempfile.gettempdir(), f"hbm-core-{uid}", "fmu")


def alias(name):
    """The name under which this build imports a bundled package: unique to the bundle's content, so
    that two builds, or a build and a host that imported its own hbm_core, never share a module."""
    return f"{name}_{MANIFEST['digest'][:16]}"


def _names():
    return {p: alias(p) for p in MANIFEST.get("packages", [])}


def _tree_items(folder, packages):
    """(relative path, file) of the packages' files under folder, sources and data only: not the
    __pycache__ folders (the kernels compiled at build, and what numba and Python add at run time) and
    not dot files (this module's markers)."""
    for pkg in packages:
        for d, dirs, files in os.walk(os.path.join(folder, pkg)):
            dirs[:] = sorted(x for x in dirs if x != "__pycache__" and not x.startswith("."))
            for f in sorted(files):
                if not f.startswith("."):
                    full = os.path.join(d, f)
                    yield os.path.relpath(full, folder).replace(os.sep, "/"), full


def sources_digest(items) -> str:
    """SHA-256 over (relative path, content) pairs, in path order: the build records it for the bundle
    (MANIFEST["sources"]), and a copy whose files give another digest is damaged."""
    import hashlib
    h = hashlib.sha256()
    for rel, data in sorted(items):
        h.update(rel.encode() + b"\0" + hashlib.sha256(data).digest())
    return h.hexdigest()


def _copy_digest(folder):
    def read(path):
        with open(path, "rb") as fh:
            return fh.read()
    return sources_digest((rel, read(full)) for rel, full in _tree_items(folder, MANIFEST["packages"]))


def _intact(dest):
    """Whether the copy in dest is the bundle's: every package folder there and, where the build recorded
    the sources' digest, the same files byte for byte (a truncated or deleted source is found)."""
    if not all(os.path.isdir(os.path.join(dest, pkg)) for pkg in MANIFEST["packages"]):
        return False
    want = MANIFEST.get("sources")
    if not want:
        return True
    try:
        return _copy_digest(dest) == want
    except OSError:
        return False


def _copy_into(resources, root):
    """Copy the bundled packages into root/<key> (once; atomic); returns the folder. A copy there that
    is not the bundle's (damaged: a file cut short, deleted or changed) is replaced, and said."""
    key = f"{MANIFEST['key']}-{MANIFEST['digest'][:20]}"
    dest = os.path.join(root, key)
    exists = os.path.isdir(dest)
    if exists and _intact(dest):
        return dest
    os.makedirs(root, exist_ok=True)
    tmp = tempfile.mkdtemp(prefix=".install-", dir=root)
    try:
        for pkg in MANIFEST["packages"]:
            shutil.copytree(os.path.join(resources, pkg), os.path.join(tmp, pkg))
        set_source_mtimes(tmp)
        os.chmod(tmp, 0o777 & ~_umask())
        if exists:   # moved aside first: a rename onto a folder that holds files fails
            aside = tempfile.mkdtemp(prefix=".damaged-", dir=root)
            try:
                os.rename(dest, os.path.join(aside, "copy"))
            except OSError:
                pass   # another process replaced it first
        os.rename(tmp, dest)  # atomic; another process may have won
        if exists:
            shutil.rmtree(aside, ignore_errors=True)
            _setup_log.append((WARNING, f"the FMU's cached copy of its packages in {dest} was damaged (its files "
                                        f"differ from the FMU's): it was made again from the FMU"))
    except OSError:
        shutil.rmtree(tmp, ignore_errors=True)
        if not (os.path.isdir(dest) and _intact(dest)):
            raise
    return dest


def os_reason(exc) -> str:
    """Why a folder could not take the copy, in a few words: 'full (No space left on device)' or 'not
    writable (<the system's text>)'; a shutil.Error (one entry per file) by its first file's error."""
    import errno
    if isinstance(exc, shutil.Error) and exc.args and isinstance(exc.args[0], list) and exc.args[0]:
        first = exc.args[0][0]
        text = str(first[-1]) if isinstance(first, tuple) else str(first)
        if "No space left" in text:
            return "full (No space left on device)"
        more = len(exc.args[0]) - 1
        return f"not writable ({text[:300]}" + (f", and {more} more files)" if more else ")")
    if getattr(exc, "errno", None) == errno.ENOSPC:
        return "full (No space left on device)"
    return f"not writable ({(exc.strerror or str(exc))[:300]})"


def set_source_mtimes(folder):
    """Every .py and .pyc of the installed copy gets the fixed SOURCE_MTIME (see there)."""
    for d, _, files in os.walk(folder):
        for f in files:
            if f.endswith(".py"):
                os.utime(os.path.join(d, f), (SOURCE_MTIME, SOURCE_MTIME))


def _install(resources):
    """The folder holding the bundled packages: a stable copy per user (numba's cache lives beside the
    sources), in the cache folder, else in a temporary folder (said once), else resources/ itself."""
    root = cache_root()
    try:
        return _copy_into(resources, root)
    except OSError as exc:
        why = os_reason(exc)
    if "HBM_CORE_FMU_CACHE" not in os.environ:
        try:
            folder = _copy_into(resources, _temp_root())
            _setup_log.append((WARNING, f"the cache folder {root} is {why}: using the temporary folder "
                                        f"{os.path.dirname(folder)} instead (set HBM_CORE_FMU_CACHE to a writable "
                                        f"folder to keep it)"))
            return folder
        except OSError:
            pass
    _setup_log.append((WARNING, f"cannot use the cache folder {root}, {why}: the bundled packages run from the "
                                f"resources folder, and numba compiles them in every process; set "
                                f"HBM_CORE_FMU_CACHE to a writable folder"))
    return resources


def _umask():
    m = os.umask(0)
    os.umask(m)
    return m


class _AliasImport:
    """``__import__`` for the bundled modules: an absolute import of a bundled package (``import
    hbm_core.model``, ``from pythonfmu import Real``) gets this build's copy (``hbm_core_<digest>``);
    everything else is the ordinary import."""

    def __init__(self, names):
        self.names = names

    def __call__(self, name, globals=None, locals=None, fromlist=(), level=0):
        if level == 0:
            top, dot, rest = name.partition(".")
            if top in self.names:
                name = self.names[top] + dot + rest
        return __import__(name, globals, locals, fromlist, level)


def _builtins_for(names):
    import builtins
    b = dict(vars(builtins))
    b["__import__"] = _AliasImport(names)
    return b


class _Finder:
    """Finds this build's packages under their digest names (sys.meta_path). Each module is an
    ordinary source module; only its ``__builtins__`` differ (their ``__import__`` is _AliasImport),
    so the sources are not rewritten and relative imports work as they are."""

    def __init__(self, folder, names):
        self.folder = folder
        self.top = {v: k for k, v in names.items()}   # alias -> package folder name
        self.builtins = _builtins_for(names)

    def find_spec(self, fullname, path=None, target=None):
        import importlib.util
        top, _, rest = fullname.partition(".")
        if top not in self.top:
            return None
        base = os.path.join(self.folder, self.top[top], *rest.split(".")) if rest else \
            os.path.join(self.folder, self.top[top])
        if os.path.isdir(base):
            init = os.path.join(base, "__init__.py")
            return importlib.util.spec_from_file_location(fullname, init, loader=_Loader(fullname, init, self),
                                                          submodule_search_locations=[base])
        if os.path.isfile(base + ".py"):
            return importlib.util.spec_from_file_location(fullname, base + ".py",
                                                          loader=_Loader(fullname, base + ".py", self))
        return None


def _loader_class():
    from importlib.machinery import SourceFileLoader

    class Loader(SourceFileLoader):
        def __init__(self, fullname, path, finder):
            super().__init__(fullname, path)
            self.finder = finder

        def exec_module(self, module):
            module.__dict__["__builtins__"] = self.finder.builtins
            super().exec_module(module)
    return Loader


def _Loader(fullname, path, finder):
    global _LoaderClass
    if _LoaderClass is None:
        _LoaderClass = _loader_class()
    return _LoaderClass(fullname, path, finder)


_LoaderClass = None
_finder = None


def import_bundled(name):
    """A module of this build's bundle by its plain name (``hbm_core.fmu_slave``)."""
    import importlib
    top, dot, rest = name.partition(".")
    names = _names()
    return importlib.import_module(names.get(top, top) + dot + rest)


def _prepare(resources):
    """Once per process: this build's packages importable under their digest names; returns the folder
    they are imported from (their per-user copy, or resources/)."""
    global _finder, _folder
    if _folder is not None:
        return _folder
    pkgs = MANIFEST["packages"]
    folder = resources
    if pkgs:
        folder = _install(resources)
        _finder = _Finder(folder, _names())
        sys.meta_path.insert(0, _finder)
        _setup_log.append((OK, f"using the FMU's bundled {pkgs[0]} from {folder}"))
        _setup_log.append((OK, f"the bundled {', '.join(pkgs)} are imported as {', '.join(_names().values())}: "
                               f"private to this build (another FMU or the host may have its own)"))
    _folder = folder
    return folder


def _setup(resources):
    """Once per process: this build's packages importable (_prepare), and its kernels compiled (or loaded
    from the compiled cache shipped in the FMU)."""
    global _ready
    if _ready:
        return
    folder = _prepare(resources)
    global _compiled
    warm = MANIFEST.get("warm_up")
    if warm and _numba_note() and folder != resources:
        _compiled = _warm_up(folder, warm, resources)
    _ready = True


_folder = None
#: what compiling the kernels every run needs takes in an FMU host, and the HBM start's at its first use, on the
#: 2-core development machine, idle to busy (docs/performance.md "Kernels for every CPython")
COMPILE_TIME = "12-60 s on a 2-core machine, idle to busy"
HBM_COMPILE_TIME = "12-45 s more"
_announced = False


def setup_notice(resources):
    """The Warning that the binary logs *before* the first fmi2Instantiate of a process runs the one-time
    setup, when that setup will compile the kernels (they do not fit this numba, Python or CPU, and no
    earlier process compiled them here): the master's user learns why the call takes long, and how long,
    before it does. '' otherwise. Never raises (a failure here leaves the setup to say what is wrong)."""
    global _announced
    try:
        if isinstance(resources, bytes):
            resources = os.fsdecode(resources)
        if _ready or not MANIFEST.get("warm_up") or not MANIFEST["packages"]:
            return ""
        folder = _prepare(resources)
        if folder == resources:
            return ""
        import hashlib
        import numba  # noqa: F401  (without numba nothing is compiled: _numba_note says what that costs)
        tag = kernel_tag()
        shipped = shipped_tags()
        tag_id = hashlib.sha256(json.dumps(tag, sort_keys=True).encode()).hexdigest()[:16]
        if tag in shipped or os.path.exists(os.path.join(folder, f".compiled-{tag_id}")):
            return ""   # the shipped kernels load, or an earlier process compiled them here
    except Exception:   # noqa: BLE001
        return ""
    _announced = True
    why = (f"the FMU ships kernels for {_tags_text(shipped)}" if shipped else "the FMU ships no compiled kernels")
    return (f"first use of this FMU with numba {tag['numba']}, Python {tag['python']}, CPU {tag['cpu'][1]} "
            f"({why}): compiling the time-stepping kernels now, once, which takes {COMPILE_TIME}, and the first "
            f"init = hbm start compiles its own ({HBM_COMPILE_TIME}); they are cached in {folder}, and later "
            f"processes load them in about a second")


_compiled = False
_prebuilding = False


def _numba_note():
    """True if numba imports; else a Warning that says what it costs and how to install it."""
    try:
        import numba  # noqa: F401
        return True
    except Exception as exc:  # ImportError, or numba refusing this numpy
        _setup_log.append((WARNING, f"numba does not import in this Python ({sys.executable}: "
                                    f"{type(exc).__name__}: {exc}): the integrator runs as plain Python, "
                                    f"{MANIFEST.get('no_numba_cost', 'several times slower')}; install it with: "
                                    f"{sys.executable} -m pip install numba"))
        return False


def shipped_tags():
    """The kernel tags (kernel_tag()) the FMU ships compiled kernels for: the build's Python first, then each
    other CPython the build compiled them with (build-fmu --python; pyenv's)."""
    k = MANIFEST.get("kernels")
    return [k] if isinstance(k, dict) else [t for t in (k or []) if isinstance(t, dict)]


def _tags_text(tags):
    return "; ".join(f"numba {t['numba']}, Python {t['python']}, CPU {t['cpu'][1]}" for t in tags)


def kernel_tag():
    """What numba's compiled cache depends on: numba's version, Python's, and the CPU (numba's
    magic tuple: target triple, CPU name, features)."""
    import numba
    from numba.core.registry import cpu_target
    magic = cpu_target.target_context.codegen().magic_tuple()
    return {"numba": numba.__version__, "python": f"{sys.version_info[0]}.{sys.version_info[1]}",
            "cpu": list(magic)}


def _kernel_files(folder):
    """numba's cache files under folder (index .nbi, data .nbc), in path order."""
    out = []
    for d, dirs, files in os.walk(folder):
        dirs.sort()
        out += [os.path.join(d, f) for f in sorted(files) if f.endswith((".nbi", ".nbc"))]
    return out


def _kernels_digest(folder):
    import hashlib
    h = hashlib.sha256()
    for f in _kernel_files(folder):
        with open(f, "rb") as fh:
            h.update(os.path.relpath(f, folder).encode() + b"\0" + hashlib.sha256(fh.read()).digest())
    return h.hexdigest()


def _warm_up(folder, spec, resources=None):
    """Load the kernels compiled at build (shipped in the FMU), or compile them when they do not fit this
    numba, Python or CPU. A marker per tag records the digest of numba's cache files after a warm-up
    that worked: while they are unchanged nothing is loaded here (the run loads what it uses). Cache
    files that cannot be loaded (cut short, overwritten) are deleted, the FMU's own copies put back where
    they fit this numba, Python and CPU (else the kernels are compiled again), once; if that fails too,
    the Warning names the folder to delete."""
    import hashlib
    tag = kernel_tag()
    tag_id = hashlib.sha256(json.dumps(tag, sort_keys=True).encode()).hexdigest()[:16]
    marker = os.path.join(folder, f".compiled-{tag_id}")
    try:
        with open(marker, encoding="utf-8") as fh:
            if json.load(fh).get("kernels") == _kernels_digest(folder):
                return True
    except (OSError, ValueError, AttributeError):
        pass   # no marker, an older one, or the cache files changed since: load (or compile) them
    shipped = shipped_tags()
    mod, fn = spec.split(":")
    # shipped kernels: load them all (seconds); to be compiled here: only what every run needs now, the rest
    # (the HBM start's) at its first use (warm_up's docstring)
    everything = tag in shipped or _prebuilding
    t0 = time.perf_counter()
    try:
        with _Compiles() as compiles:
            if getattr(import_bundled(mod), fn)(everything) is False:
                return False  # nothing to compile (numba disabled)
    except Exception as exc:
        damaged = _kernel_files(folder)
        for f in damaged:
            try:
                os.remove(f)
            except OSError:
                pass
        restored = _restore_shipped_kernels(resources, folder) if tag in shipped else 0
        try:
            _reload_bundled()
            getattr(import_bundled(mod), fn)(everything)
        except Exception as exc2:
            _setup_log.append((WARNING, f"the numerical kernels cached in {folder} cannot be loaded or compiled "
                                        f"({type(exc2).__name__}: {str(exc2)[:200]}): delete that folder and run "
                                        f"again"))
            return False
        dt = time.perf_counter() - t0
        _setup_log.append((WARNING, f"the numerical kernels cached in {folder} could not be loaded "
                                    f"({type(exc).__name__}: {str(exc)[:200]}): their {len(damaged)} cache files "
                                    f"were deleted and " + (f"the FMU's own {restored} put back" if restored else
                                                            "the kernels compiled again") + f", in {dt:.1f} s"))
        _write_marker(marker, folder, dt)
        return True
    dt = time.perf_counter() - t0
    if tag in shipped:
        _setup_log.append((OK, f"loaded the numerical kernels compiled at build (numba {tag['numba']}, Python "
                               f"{tag['python']}, CPU {tag['cpu'][1]}) in {dt:.1f} s"))
    elif not compiles.count:   # compiled by an earlier process here (the marker changed with the kernels added since)
        _setup_log.append((OK, f"loaded the numerical kernels compiled on this machine earlier (numba {tag['numba']}, "
                               f"Python {tag['python']}, CPU {tag['cpu'][1]}; cached in {folder}) in {dt:.1f} s"))
    else:
        why = "" if not shipped else (f"; the FMU ships kernels for {_tags_text(shipped)}, this is numba {tag['numba']}, "
                                      f"Python {tag['python']}, CPU {tag['cpu'][1]}")
        # a Warning, unless setup_notice gave it before the compiling began (one Warning for one event)
        _setup_log.append((OK if _announced else WARNING,
                           f"first use of this FMU on this machine: compiled the time-stepping kernels once, "
                           f"in {dt:.1f} s (cached in {folder}; later processes load them from there; an init = hbm "
                           f"start compiles its own at its first use){why}"))
    _write_marker(marker, folder, dt)
    return True


class _Compiles:
    """Counts numba's compilations (not its cache loads: numba signals only the first) while active."""

    def __enter__(self):
        self.count, self._listener = 0, None
        try:
            from numba.core import event
        except Exception:   # noqa: BLE001 - no numba: nothing compiles
            return self
        outer = self

        class _Listener(event.Listener):
            def on_start(self, ev):
                pass

            def on_end(self, ev):
                outer.count += 1

        self._listener = _Listener()
        event.register("numba:compile", self._listener)
        return self

    def __exit__(self, *exc):
        if self._listener is not None:
            from numba.core import event
            event.unregister("numba:compile", self._listener)
        return False


def _restore_shipped_kernels(resources, folder):
    """Copy the kernels compiled at build (resources/<package>/**/*.nbi, *.nbc) into the copy in folder;
    returns how many files."""
    n = 0
    if not resources or os.path.abspath(resources) == os.path.abspath(folder):
        return 0
    for pkg in MANIFEST["packages"]:
        base = os.path.join(resources, pkg)
        for f in _kernel_files(base):
            dst = os.path.join(folder, pkg, os.path.relpath(f, base))
            try:
                os.makedirs(os.path.dirname(dst), exist_ok=True)
                shutil.copyfile(f, dst + ".part")
                os.replace(dst + ".part", dst)
                n += 1
            except OSError:
                pass
    return n


def _write_marker(marker, folder, dt):
    try:
        tmp = f"{marker}.{os.getpid()}.part"
        with open(tmp, "w", encoding="utf-8") as fh:
            json.dump({"kernels": _kernels_digest(folder), "seconds": round(dt, 3)}, fh)
        os.replace(tmp, marker)
    except OSError:
        pass


def _reload_bundled():
    """Forget this build's imported modules (after their kernels' cache files were deleted, numba's
    dispatchers must be made again to compile instead of loading)."""
    names = tuple(_names().values())
    for m in [m for m in sys.modules if m.split(".")[0] in names]:
        del sys.modules[m]


def prebuild(resources, cache):
    """At build (fmu_src/build.py, in a fresh process): install the bundle into cache and compile its
    kernels there; returns (the installed folder, the kernel tag)."""
    global _prebuilding
    os.environ["HBM_CORE_FMU_CACHE"] = cache
    _prebuilding = True    # every kernel, to be shipped
    _setup(resources)
    folder = _finder.folder if _finder else resources
    return folder, (kernel_tag() if _compiled else None)


def _slave_class():
    global _slave_mod
    if _slave_mod is None:
        import importlib.util
        name = alias(MANIFEST["slave_module"]) if "digest" in MANIFEST else MANIFEST["slave_module"]
        path = os.path.join(_resources, MANIFEST["slave_module"] + ".py")
        spec = importlib.util.spec_from_file_location(name, path)
        m = importlib.util.module_from_spec(spec)
        m.__dict__["__builtins__"] = _builtins_for(_names())
        sys.modules[name] = m
        keep = sys.dont_write_bytecode   # no __pycache__ written into the FMU's resources/ (it may be shared
        sys.dont_write_bytecode = True   # and read-only; the packages' bytecode lives in their per-user copy)
        try:
            spec.loader.exec_module(m)
        except BaseException:
            del sys.modules[name]
            raise
        finally:
            sys.dont_write_bytecode = keep
        _slave_mod = m
    return getattr(_slave_mod, MANIFEST["slave_class"])


_resources = _HERE


def instantiate(name, resources, visible, logging_on):
    global _resources
    if isinstance(resources, bytes):   # from the binary: the path's bytes on disk (a non-ASCII folder works
        resources = os.fsdecode(resources)  # whatever the interpreter's filesystem encoding)
    _resources = resources
    _setup(resources)
    inst = Instance(_slave_class(), name, resources, visible)
    for status, msg in _setup_log:
        inst.log_queue.append(_Msg(status, "logInit", msg))
    _setup_log.clear()
    return inst


# --------------------------------------------------------------------------------------- errors
def _is_interrupt(exc):
    # hbm_core.common.errors.is_interrupt, again: this module runs before (and without) the slave's packages
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


def describe_exception(fn, exc):
    """(status, category, message, interrupted) for an exception raised in the FMI function fn."""
    if _is_interrupt(exc):
        return (ERROR, "logStatusError", f"{fn}: interrupted (KeyboardInterrupt); the instance can be reset or "
                                         f"freed", True)
    status = getattr(exc, "fmi_status", None)
    if status in (WARNING, DISCARD, ERROR):
        return status, _CATEGORY[status], printable(f"{fn}: {exc}"), False
    tb = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
    return ERROR, "logStatusError", printable(f"{fn}: internal error: {exc!r}\n{tb}"), False


# ------------------------------------------------------------------------------------- instance
#: the fmi2Get/fmi2Set type of each kind of variable (FMI 2.0: an Enumeration is read and set as an Integer)
_ACCESS = {"Enumeration": "Integer"}
_KINDS = ("Enumeration", "Real", "Integer", "Boolean", "String")


def _kind(var):
    """The FMI type of a variable: the first of _KINDS among its classes (a slave may subclass them)."""
    return next((c.__name__ for c in type(var).__mro__ if c.__name__ in _KINDS), type(var).__name__)


class Instance:
    """One FMU instance: a slave and the generic FMI rules around it."""

    def __init__(self, cls, name, resources, visible):
        enums = import_bundled("pythonfmu.enums") if "pythonfmu" in MANIFEST.get("packages", []) else None
        if enums is None:
            from pythonfmu import enums
        Fmi2Causality, Fmi2Variability = enums.Fmi2Causality, enums.Fmi2Variability
        self._causality, self._variability = Fmi2Causality, Fmi2Variability
        self._cls, self._kw = cls, dict(instance_name=name, resources=resources, visible=bool(visible))
        self.log_queue = []
        self._new_slave()

    def _new_slave(self):
        s = self._cls(**self._kw)
        s.log_queue = self.log_queue
        self.slave = s
        self.vars = s.vars
        self.mode = "instantiated"

    def log_categories(self):
        return list(self.slave.log_categories)

    # ---- checks --------------------------------------------------------------------------------
    def _check(self, fn, vrs, typ, setting):
        C, V = self._causality, self._variability
        for vr in vrs:
            var = self.vars.get(vr)
            if var is None:
                raise Failure(f"unknown value reference {vr}")
            kind = _kind(var)
            if _ACCESS.get(kind, kind) != typ:
                how = f" (read and set with fmi2GetInteger / fmi2SetInteger)" if kind in _ACCESS else ""
                raise Failure(f"{var.name} (value reference {vr}) is a{'n' if kind[0] in 'IE' else ''} {kind}{how}, "
                              f"not a{'n' if typ[0] in 'I' else ''} {typ}")
            if not setting:
                continue
            if var.causality in (C.output, C.calculatedParameter, C.local) or var.variability == V.constant \
                    or var.setter is None:
                what = {C.output: "an output", C.calculatedParameter: "a calculated parameter"}.get(
                    var.causality, "not settable")
                raise Failure(f"{var.name} is {what} and cannot be set")
            if var.variability == V.fixed and self.mode not in ("instantiated", "initialization"):
                raise Failure(f"parameter {var.name} is fixed: it can be set only before fmi2ExitInitializationMode "
                              f"(use fmi2Reset to change it)")

    def get_real(self, vrs):
        self._check("fmi2GetReal", vrs, "Real", False)
        return self.slave.get_real(vrs)

    def get_integer(self, vrs):
        self._check("fmi2GetInteger", vrs, "Integer", False)
        return self.slave.get_integer(vrs)

    def get_boolean(self, vrs):
        self._check("fmi2GetBoolean", vrs, "Boolean", False)
        return self.slave.get_boolean(vrs)

    def get_string(self, vrs):
        self._check("fmi2GetString", vrs, "String", False)
        return self.slave.get_string(vrs)

    def set_real(self, vrs, values):
        self._check("fmi2SetReal", vrs, "Real", True)
        self.slave.set_real(vrs, values)

    def set_integer(self, vrs, values):
        self._check("fmi2SetInteger", vrs, "Integer", True)
        self.slave.set_integer(vrs, values)

    def set_boolean(self, vrs, values):
        self._check("fmi2SetBoolean", vrs, "Boolean", True)
        self.slave.set_boolean(vrs, values)

    def set_string(self, vrs, values):
        self._check("fmi2SetString", vrs, "String", True)
        for vr, v in zip(vrs, values):
            if v is None:
                raise Failure(f"{self.vars[vr].name}: a String value must not be NULL")
        self.slave.set_string(vrs, values)

    # ---- lifecycle -----------------------------------------------------------------------------
    def setup_experiment(self, tol_defined, tol, start, stop_defined, stop):
        if stop_defined and not stop >= start:
            raise Failure(f"stopTime = {stop!r} must be >= startTime = {start!r}")
        self.slave.setup_experiment(start, stop if stop_defined else None, tol if tol_defined else None)

    def enter_initialization_mode(self):
        self.slave.enter_initialization_mode()
        self.mode = "initialization"

    def exit_initialization_mode(self):
        self.slave.exit_initialization_mode()
        self.mode = "running"

    def do_step(self, t, h, no_set_prior):
        if self.slave.do_step(t, h) is False:
            raise _Discard("the slave discarded the step")

    def after_native_step(self, code, t, h):
        self.slave.after_native_step(code, t, h)

    def terminate(self):
        self.slave.terminate()
        self.mode = "terminated"

    def reset(self):
        self._new_slave()

    def free(self):
        self.slave = None

    def time(self):
        f = getattr(self.slave, "fmi_time", None)
        return float(f()) if f else 0.0

    def native(self):
        f = getattr(self.slave, "native_interface", None)
        return f() if (f and self.mode == "running") else None

    # ---- FMU state -----------------------------------------------------------------------------
    def get_state(self):
        # the GUID: two FMUs of this binary in one process share the state's Python type, and a slave
        # (pythonfmu's default) may restore any dict it is given
        return {"guid": MANIFEST.get("guid"), "mode": self.mode, "slave": self.slave._get_fmu_state()}

    def set_state(self, obj):
        if not isinstance(obj, dict) or set(obj) != {"guid", "mode", "slave"}:
            raise Failure("the FMU state is not one of this FMU's")
        if obj["guid"] != MANIFEST.get("guid"):
            raise Failure(f"the FMU state comes from another FMU (GUID {str(obj['guid'])[:40]}; this one is "
                          f"{MANIFEST.get('guid')}): nothing was changed")
        self.slave._set_fmu_state(obj["slave"])
        self.mode = obj["mode"]
        return self.mode

    def serialize(self, obj):
        header = json.dumps({"guid": MANIFEST["guid"], "model": MANIFEST["slave_class"], "mode": obj["mode"]})
        return _STATE_MAGIC + header.encode() + b"\n" + self.slave._fmu_state_to_bytes(obj["slave"])

    def deserialize(self, blob):
        def bad(why):
            return Failure(f"the {len(blob)} bytes are not a serialized state of this FMU: {why}")
        if not blob.startswith(_STATE_MAGIC):
            raise bad("they do not start with this FMU's marker")
        if len(blob) > _MAX_STATE:
            raise bad(f"larger than {_MAX_STATE >> 20} MiB")
        head, sep, body = blob[len(_STATE_MAGIC):].partition(b"\n")
        try:
            header = json.loads(head.decode())
            guid, mode = header["guid"], header["mode"]
        except (ValueError, KeyError, TypeError) as exc:
            raise bad(f"malformed header ({exc})") from None
        if guid != MANIFEST["guid"]:
            raise bad(f"they come from another build of it (GUID {str(guid)[:40]}, this one is {MANIFEST['guid']})")
        try:
            state = self.slave._fmu_state_from_bytes(body)
        except (ValueError, TypeError) as exc:
            raise bad(f"malformed body ({exc})") from None
        return {"guid": guid, "mode": mode, "slave": state}


class _Discard(Exception):
    fmi_status = DISCARD
