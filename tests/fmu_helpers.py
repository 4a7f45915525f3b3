"""Drive the HypoidGearPair FMU: fmpy's FMU2Slave with captured log messages, and scripts of FMI calls
run the same way in fmpy (this process) and in the C master tests/fmi2_master.c (a fresh process)."""

import ctypes
import os
import shutil
import uuid
from ctypes import byref

from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, defaultCallbacks

import procs

STATUS = ["ok", "warning", "discard", "error", "fatal", "pending"]
HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def enum_items(md):
    """{variable: {item name: value}} of the Enumeration variables of a model description."""
    types = {t.name: {it.name: int(it.value) for it in t.items} for t in md.typeDefinitions}
    return {v.name: types[v.declaredType.name] for v in md.modelVariables if v.type == "Enumeration"}


def vr_of(md):
    """{name: value reference}, and for every Enumeration item 'name=item': its value (for the scripts)."""
    out = {v.name: v.valueReference for v in md.modelVariables}
    for name, items in enum_items(md).items():
        out.update({f"{name}={k}": val for k, val in items.items()})
    return out


class Runner:
    def __init__(self, unzipdir, start=None, t0=0.0, init=True):
        self.md = read_model_description(unzipdir)
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.enums = enum_items(self.md)
        self.log = []
        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(self._logger)
        cb.allocateMemory = defaultCallbacks.allocateMemory
        cb.freeMemory = defaultCallbacks.freeMemory
        self._cb = cb
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=unzipdir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName="gear_" + uuid.uuid4().hex[:6])
        self.fmu.instantiate(callbacks=cb, loggingOn=True)
        self.t = t0
        self.fmu.setupExperiment(startTime=t0)
        if start:
            self.set(**start)
        if init:
            self.initialize()

    def _logger(self, env, name, status, category, message):
        self.log.append((STATUS[status], category.decode() if category else "", message.decode()))

    def initialize(self):
        """Enter and exit initialisation mode; returns the status name of the exit."""
        self.fmu.enterInitializationMode()
        return self.status(self.fmu.exitInitializationMode)

    @staticmethod
    def status(fn, *args):
        """The status name of an fmpy call ('ok', 'discard', 'error', ...) instead of an exception."""
        try:
            fn(*args)
        except FMICallException as e:
            return STATUS[e.status]
        return "ok"

    def set(self, **kw):
        """Set variables (an Enumeration by item name or value); returns the status name of the last set."""
        st = "ok"
        for k, v in kw.items():
            var = self.vars[k]
            vr = [var.valueReference]
            if var.type == "Enumeration" and isinstance(v, str):
                v = self.enums[k][v]
            st = self.status({"Real": self.fmu.setReal, "Integer": self.fmu.setInteger,
                              "Enumeration": self.fmu.setInteger, "Boolean": self.fmu.setBoolean,
                              "String": self.fmu.setString}[var.type], vr, [v])
            if st != "ok":
                return st
        return st

    def get(self, *names):
        out = []
        for k in names:
            var = self.vars[k]
            vr = [var.valueReference]
            getter = {"Real": self.fmu.getReal, "Integer": self.fmu.getInteger, "Enumeration": self.fmu.getInteger,
                      "Boolean": self.fmu.getBoolean, "String": self.fmu.getString}[var.type]
            val = getter(vr)[0]
            out.append(val.decode() if isinstance(val, bytes) else val)
        return out if len(out) > 1 else out[0]

    def step(self, h):
        """doStep; returns the status name ('ok', 'discard', 'error' ...) instead of raising."""
        try:
            self.fmu.doStep(currentCommunicationPoint=self.t, communicationStepSize=h)
        except FMICallException as e:
            return STATUS[e.status]
        self.t += h
        return "ok"

    def messages(self, *status):
        return [m for s, c, m in self.log if s in status]

    def errors(self):
        return self.messages("error")

    def reset(self):
        self.fmu.reset()
        self.t = 0.0
        self.fmu.setupExperiment(startTime=0.0)

    def free(self):
        try:
            self.fmu.terminate()
        except FMICallException:
            pass
        self.fmu.freeInstance()


# --------------------------------------------------------------------------------------- scripts
def c_master(out_dir):
    """Compile tests/fmi2_master.c with cc; returns the executable's path."""
    cc = shutil.which("cc") or shutil.which("gcc")
    assert cc, "a C compiler (cc) is needed to build the test master"
    exe = os.path.join(out_dir, "fmi2_master")
    r = procs.run([cc, "-O2", "-Wall", "-Werror", "-std=c11", "-D_GNU_SOURCE", f"-I{ROOT}/fmu_src",
                   os.path.join(HERE, "fmi2_master.c"), "-o", exe, "-ldl"], timeout=300)
    assert r.returncode == 0, r.stderr
    return exe


def only_path_env():
    return {"PATH": os.environ.get("PATH", "/usr/bin:/bin")}


def run_c(exe, unzipdir, commands, env=None, timeout=600):
    """Run a script in the C master in a fresh process (by default with only PATH in the environment).
    Returns (returncode, stdout lines, log lines)."""
    md = read_model_description(unzipdir)
    r = procs.run([exe, unzipdir, md.coSimulation.modelIdentifier, md.guid, *map(str, commands)],
                  env=only_path_env() if env is None else env, timeout=timeout)
    logs = [ln for ln in r.stderr.splitlines() if ln.startswith("LOG ")]
    return r.returncode, r.stdout.splitlines(), logs, r.stderr


class FmpyScript:
    """The C master's script language, run through fmpy's raw function table in this process; prints the
    same lines."""

    def __init__(self, unzipdir):
        self.unzipdir = unzipdir
        self.md = read_model_description(unzipdir)
        self.out, self.logs = [], []
        self.inst, self.t, self.fmus = [], [], []
        self.cur = -1
        self.state = ctypes.c_void_p()
        self.blob = b""
        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(self._logger)
        cb.allocateMemory = defaultCallbacks.allocateMemory
        cb.freeMemory = defaultCallbacks.freeMemory
        self.cb = cb

    def _logger(self, env, name, status, category, message):
        self.logs.append(f"LOG {name.decode()} {STATUS[status]} {category.decode()} {message.decode()}")

    def _f(self, name):
        return self.fmus[self.cur]._functions[name]

    def run(self, commands):
        from fmpy.fmi2 import fmi2Real, fmi2Integer, fmi2String, fmi2ValueReference
        cmds = [str(c) for c in commands]
        i = 0
        while i < len(cmds):
            c = cmds[i]
            arg = (lambda k=1: cmds[i + k])
            C = self.inst[self.cur] if self.cur >= 0 else None
            put = (lambda s: self.out.append(f"{c} {STATUS[s]}"))
            if c == "inst":
                fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzipdir,
                                modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=arg())
                fmu._cb = self.cb
                inst = fmu._functions["fmi2Instantiate"](
                    arg().encode(), 1, self.md.guid.encode(),
                    ("file://" + os.path.join(self.unzipdir, "resources")).encode(), byref(self.cb), 0, 1)
                fmu.component = inst
                self.fmus.append(fmu)
                self.inst.append(inst)
                self.t.append(0.0)
                self.cur = len(self.inst) - 1
                self.out.append(f"inst {self.cur} {'ok' if inst else 'null'}")
                i += 1
            elif c.startswith("@"):
                self.cur = int(c[1:])
            elif c in ("setup", "setupstop", "setuptol"):
                self.t[self.cur] = float(arg())
                if c == "setup":
                    put(self._f("fmi2SetupExperiment")(C, 0, 0.0, self.t[self.cur], 0, 0.0))
                elif c == "setuptol":
                    put(self._f("fmi2SetupExperiment")(C, 1, float(arg(2)), self.t[self.cur], 0, 0.0))
                    i += 1
                else:
                    put(self._f("fmi2SetupExperiment")(C, 0, 0.0, self.t[self.cur], 1, float(arg(2))))
                    i += 1
                i += 1
            elif c in ("enter", "exit", "term", "reset"):
                name = {"enter": "fmi2EnterInitializationMode", "exit": "fmi2ExitInitializationMode",
                        "term": "fmi2Terminate", "reset": "fmi2Reset"}[c]
                s = self._f(name)(C)
                if c == "reset":
                    self.t[self.cur] = 0.0
                put(s)
            elif c == "free":
                self._f("fmi2FreeInstance")(C)
                self.inst[self.cur] = None
                self.out.append("free done")
            elif c == "unload":
                self.out.append("unload 0")
            elif c in ("setr", "seti", "setb", "sets"):
                vr = (fmi2ValueReference * 1)(int(arg()))
                v = arg(2)
                if c == "setr":
                    s = self._f("fmi2SetReal")(C, vr, 1, (fmi2Real * 1)(float(v)))
                elif c == "sets":
                    s = self._f("fmi2SetString")(C, vr, 1, (fmi2String * 1)(v.encode("utf-8", "surrogateescape")))
                else:
                    s = self._f("fmi2SetInteger" if c == "seti" else "fmi2SetBoolean")(C, vr, 1, (fmi2Integer * 1)(int(v)))
                put(s)
                i += 2
            elif c in ("getr", "geti", "getb", "gets"):
                vr = (fmi2ValueReference * 1)(int(arg()))
                if c == "getr":
                    v = (fmi2Real * 1)(0.0)
                    s = self._f("fmi2GetReal")(C, vr, 1, v)
                    self.out.append(f"getr {STATUS[s]} {v[0]!r}")
                elif c == "gets":
                    v = (fmi2String * 1)()
                    s = self._f("fmi2GetString")(C, vr, 1, v)
                    self.out.append(f"gets {STATUS[s]} {v[0].decode() if v[0] is not None else '(null)'}")
                else:
                    v = (fmi2Integer * 1)(0)
                    s = self._f("fmi2GetInteger" if c == "geti" else "fmi2GetBoolean")(C, vr, 1, v)
                    self.out.append(f"{c} {STATUS[s]} {v[0]}")
                i += 1
            elif c in ("step", "stepat"):
                t = self.t[self.cur] if c == "step" else float(arg())
                h = float(arg() if c == "step" else arg(2))
                s = self._f("fmi2DoStep")(C, t, h, 1)
                if s <= 1:
                    self.t[self.cur] = t + h
                put(s)
                i += 1 if c == "step" else 2
            elif c in ("run", "runv"):   # run: one Real, printed "x T VALUE"; runv: VR,VR,..., "v T VALUES"
                n, h = int(arg()), float(arg(2))
                ids = [int(q) for q in arg(3).split(",")]
                vr = (fmi2ValueReference * len(ids))(*ids)
                v = (fmi2Real * len(ids))()
                s = 0
                for _ in range(n):
                    s = self._f("fmi2DoStep")(C, self.t[self.cur], h, 1)
                    if s != 0:
                        break
                    self.t[self.cur] += h
                    s = self._f("fmi2GetReal")(C, vr, len(ids), v)
                    if s != 0:
                        break
                    self.out.append(("x " if c == "run" else "v ") + " ".join(repr(q) for q in (self.t[self.cur], *v)))
                put(s)
                i += 3
            elif c == "getstate":
                put(self._f("fmi2GetFMUstate")(C, byref(self.state)))
            elif c == "setstate":
                put(self._f("fmi2SetFMUstate")(C, self.state))
            elif c == "freestate":
                put(self._f("fmi2FreeFMUstate")(C, byref(self.state)))
            elif c == "ser":
                n = ctypes.c_size_t()
                s = self._f("fmi2SerializedFMUstateSize")(C, self.state, byref(n))
                if s == 0:
                    buf = ctypes.create_string_buffer(n.value)
                    s = self._f("fmi2SerializeFMUstate")(C, self.state, buf, n)
                    self.blob = buf.raw
                self.out.append(f"ser {STATUS[s]} {n.value}")
            elif c in ("deser", "deserhex"):
                data = self.blob if c == "deser" else bytes.fromhex(arg())
                st = ctypes.c_void_p()
                buf = ctypes.create_string_buffer(data, len(data))
                s = self._f("fmi2DeSerializeFMUstate")(C, buf, len(data), byref(st))
                if s == 0 and c == "deser":
                    if self.state:
                        self._f("fmi2FreeFMUstate")(C, byref(self.state))
                    self.state = st
                put(s)
                i += 0 if c == "deser" else 1
            elif c == "debug":
                on = int(arg())
                if i + 2 < len(cmds) and cmds[i + 2].startswith("l"):
                    cats = (ctypes.c_char_p * 1)(cmds[i + 2].encode())
                    put(self._f("fmi2SetDebugLogging")(C, on, 1, cats))
                    i += 1
                else:
                    put(self._f("fmi2SetDebugLogging")(C, on, 0, None))
                i += 1
            elif c == "cancel":
                put(self._f("fmi2CancelStep")(C))
            elif c in ("setrd", "getrd"):
                vr = (fmi2ValueReference * 1)(int(arg()))
                name = "fmi2SetRealInputDerivatives" if c == "setrd" else "fmi2GetRealOutputDerivatives"
                put(self._f(name)(C, vr, 1, (fmi2Integer * 1)(1), (fmi2Real * 1)(0.0)))
                i += 1
            elif c == "dirder":
                u, k = (fmi2ValueReference * 1)(int(arg())), (fmi2ValueReference * 1)(int(arg(2)))
                put(self._f("fmi2GetDirectionalDerivative")(C, u, 1, k, 1, (fmi2Real * 1)(1.0), (fmi2Real * 1)(0.0)))
                i += 2
            elif c in ("gstatus", "grstatus", "gistatus", "gbstatus", "gsstatus"):
                k = int(arg())
                typ = {"gstatus": ctypes.c_int, "grstatus": ctypes.c_double, "gistatus": ctypes.c_int,
                       "gbstatus": ctypes.c_int, "gsstatus": ctypes.c_char_p}[c]
                v = typ() if typ is ctypes.c_char_p else typ(0 if c == "gstatus" else -1)
                name = {"gstatus": "fmi2GetStatus", "grstatus": "fmi2GetRealStatus",
                        "gistatus": "fmi2GetIntegerStatus", "gbstatus": "fmi2GetBooleanStatus",
                        "gsstatus": "fmi2GetStringStatus"}[c]
                s = self._f(name)(C, k, byref(v))
                if c == "gstatus":
                    self.out.append(f"gstatus {STATUS[s]} {STATUS[v.value] if 0 <= v.value <= 5 else '?'}")
                elif c == "grstatus":
                    self.out.append(f"grstatus {STATUS[s]} {v.value!r}")
                elif c == "gsstatus":
                    self.out.append(f"gsstatus {STATUS[s]}")
                else:
                    self.out.append(f"{c} {STATUS[s]} {v.value}")
                i += 1
            else:
                raise ValueError(f"unknown command {c}")
            i += 1
        return self.out, self.logs
