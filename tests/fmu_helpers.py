"""Drive the HypoidGearPair FMU through fmpy's FMU2Slave with captured log messages."""

import uuid
from ctypes import byref

from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, defaultCallbacks

STATUS = ["ok", "warning", "discard", "error", "fatal", "pending"]


class Runner:
    def __init__(self, unzipdir, start=None, t0=0.0, init=True):
        self.md = read_model_description(unzipdir)
        self.vars = {v.name: v for v in self.md.modelVariables}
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
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def set(self, **kw):
        for k, v in kw.items():
            var = self.vars[k]
            vr = [var.valueReference]
            {"Real": self.fmu.setReal, "Integer": self.fmu.setInteger, "Boolean": self.fmu.setBoolean,
             "String": self.fmu.setString}[
                var.type](vr, [v])

    def get(self, *names):
        out = []
        for k in names:
            var = self.vars[k]
            vr = [var.valueReference]
            getter = {"Real": self.fmu.getReal, "Integer": self.fmu.getInteger, "Boolean": self.fmu.getBoolean,
                      "String": self.fmu.getString}[var.type]
            val = getter(vr)[0]
            out.append(val.decode() if isinstance(val, bytes) else val)
        return out if len(out) > 1 else out[0]

    def step(self, h):
        """doStep; returns the status name ('ok' or 'discard' ...) instead of raising."""
        try:
            self.fmu.doStep(currentCommunicationPoint=self.t, communicationStepSize=h)
        except FMICallException as e:
            return STATUS[e.status]
        self.t += h
        return "ok"

    def errors(self):
        return [m for s, c, m in self.log if s == "error"]

    def free(self):
        try:
            self.fmu.terminate()
        except FMICallException:
            pass
        self.fmu.freeInstance()
