"""The Python half of the FMU's binary (bundled as resources/hgp_runtime.py; fmu_src/binding.c calls it).

It hosts a pythonfmu ``Fmi2Slave`` and knows nothing of the model:

* where the slave's packages come from: each bundled package is copied once into a stable,
  content-addressed folder per user (``~/.cache/hbm-core/fmu/<package>-<digest>``, or
  ``$HBM_CORE_FMU_CACHE``), so that numba's on-disk cache, which keys on the source path, is reused
  by every later process instead of compiling again in each fresh extraction folder; the first use
  compiles the kernels once, logs it and how long it took. A package the host has already imported
  (fmpy in a process that uses hbm_core) is used as it is.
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


def resource_path(uri):
    """The folder of a file: URI as the bytes on disk (os.fsdecode: right whatever the filesystem encoding;
    the binary's isolated interpreter has ASCII, and 't_uni%C3%A9' failed as a UnicodeEncodeError)."""
    from urllib.parse import unquote_to_bytes, urlparse
    if uri.startswith("file:"):
        return os.fsdecode(unquote_to_bytes(urlparse(uri).path))
    if "://" in uri:
        raise Failure(f"fmuResourceLocation {uri!r} is not a file: URI (the resources must be a local folder)")
    return uri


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
_added = []         # the sys.path entries _setup added (taken out again when the last instance is freed)
_alive = [0]        # instances not yet freed


def cache_root():
    env = os.environ.get("HBM_CORE_FMU_CACHE")
    if env:
        return env
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "hbm-core", "fmu")


def _install(resources):
    """The folder holding the bundled packages for sys.path: the stable copy, or resources/ if it fails."""
    key = f"{MANIFEST['key']}-{MANIFEST['digest'][:20]}"
    root = cache_root()
    dest = os.path.join(root, key)
    try:
        if not all(os.path.isdir(os.path.join(dest, pkg)) for pkg in MANIFEST["packages"]):
            os.makedirs(root, exist_ok=True)
            tmp = tempfile.mkdtemp(prefix=".install-", dir=root)
            try:
                for pkg in MANIFEST["packages"]:
                    shutil.copytree(os.path.join(resources, pkg), os.path.join(tmp, pkg))
                os.chmod(tmp, 0o777 & ~_umask())
                os.rename(tmp, dest)  # atomic; another process may have won
            except OSError:
                shutil.rmtree(tmp, ignore_errors=True)
                if not os.path.isdir(dest):
                    raise
        return dest
    except OSError as exc:
        _setup_log.append((WARNING, f"cannot use the cache folder {dest} ({exc.strerror or exc}): the bundled "
                                    f"packages run from the resources folder, and numba compiles them in every "
                                    f"process; set HBM_CORE_FMU_CACHE to a writable folder"))
        return resources


def _umask():
    m = os.umask(0)
    os.umask(m)
    return m


def _setup(resources):
    """Once per process: put the bundled packages on sys.path (unless the host has them) and compile
    their kernels once per machine."""
    global _ready
    if _ready:
        return
    if sys.flags.isolated:  # the binary's own interpreter (a C host): the site folders the build saw
        import site
        for d in MANIFEST.get("site_dirs", []):
            if d not in sys.path and os.path.isdir(d):
                site.addsitedir(d)
    pkgs = MANIFEST["packages"]
    hosted = [p for p in pkgs if p in sys.modules]
    if not pkgs:
        pass  # a slave script without bundled packages
    elif hosted:
        mod = sys.modules[hosted[0]]
        _setup_log.append((OK, f"using the host's {hosted[0]} {getattr(mod, '__version__', '?')} from "
                               f"{os.path.dirname(getattr(mod, '__file__', '?'))} (not the FMU's bundled copy)"))
    else:
        folder = _install(resources)
        if folder not in sys.path:
            sys.path.insert(0, folder)
            _added.append(folder)
        _setup_log.append((OK, f"using the FMU's bundled {', '.join(pkgs)} from {folder}"))
        warm = MANIFEST.get("warm_up")
        if warm and folder != resources:
            _warm_up(folder, warm)
    if resources not in sys.path:
        sys.path.append(resources)  # the slave script
        _added.append(resources)
    _ready = True


def _release_paths():
    """After the last fmi2FreeInstance: take our entries out of the host's sys.path (fmpy deletes the
    extraction folder, resources/, after a run). Safe once the packages and the slave script are imported:
    what they import later (hbm_core's PEP 562 lazy names, imports inside functions) are submodules, found
    through their package's __path__, not sys.path. Instances created later reuse the imported modules."""
    if all(m in sys.modules for m in (*MANIFEST["packages"], MANIFEST["slave_module"])):
        for d in _added:
            while d in sys.path:
                sys.path.remove(d)
        _added.clear()


def _warm_up(folder, spec):
    """Compile the kernels on the first use of this folder (marker per numba and Python version)."""
    from importlib import metadata
    try:
        tag = f"numba{metadata.version('numba')}"
    except metadata.PackageNotFoundError:
        return  # pure Python: nothing to compile
    marker = os.path.join(folder, f".compiled-{tag}-py{sys.version_info[0]}{sys.version_info[1]}")
    if os.path.exists(marker):
        try:
            os.utime(marker)
        except OSError:
            pass
        return
    mod, fn = spec.split(":")
    t0 = time.perf_counter()
    try:
        __import__(mod)
        if getattr(sys.modules[mod], fn)() is False:
            return  # nothing to compile (numba disabled)
    except Exception as exc:
        _setup_log.append((WARNING, f"compiling the numerical kernels failed ({exc!r}); they compile on first use"))
        return
    dt = time.perf_counter() - t0
    _setup_log.append((WARNING, f"first use of this FMU on this machine: compiled the numerical kernels once, in "
                                f"{dt:.1f} s (cached in {folder}; later processes load them from there)"))
    try:
        with open(marker, "w") as fh:
            fh.write(f"{dt:.3f}\n")
    except OSError:
        pass


def _slave_class():
    mod = __import__(MANIFEST["slave_module"])
    return getattr(mod, MANIFEST["slave_class"])


def instantiate(name, resources, visible, logging_on):
    _setup(resources)
    inst = Instance(_slave_class(), name, resources, visible)
    _alive[0] += 1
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
        from pythonfmu.enums import Fmi2Causality, Fmi2Variability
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
        if self.slave is not None:
            _alive[0] -= 1
            if _alive[0] <= 0:
                _release_paths()
        self.slave = None

    def time(self):
        f = getattr(self.slave, "fmi_time", None)
        return float(f()) if f else 0.0

    def native(self):
        f = getattr(self.slave, "native_interface", None)
        return f() if (f and self.mode == "running") else None

    # ---- FMU state -----------------------------------------------------------------------------
    def get_state(self):
        return {"mode": self.mode, "slave": self.slave._get_fmu_state()}

    def set_state(self, obj):
        if not isinstance(obj, dict) or set(obj) != {"mode", "slave"}:
            raise Failure("the FMU state is not one of this FMU's")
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
        return {"mode": mode, "slave": state}


class _Discard(Exception):
    fmi_status = DISCARD
