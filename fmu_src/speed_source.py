"""SpeedSource: a tiny FMI 2.0 Co-Simulation FMU of a shaft speed (a ramp), to drive the gear pair's
pinion_speed in a driveline example (docs/driveline.md) and in the tests.

speed(t) = speed_start + (speed_end - speed_start) clip((t - ramp_start) / (ramp_end - ramp_start), 0, 1)

Built with the project's binary like the gear pair (``fmu_src.build.build_speed_source``); it bundles
no package.
"""

from pythonfmu import DefaultExperiment, Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Status


class SpeedError(Exception):
    fmi_status = int(Fmi2Status.error)


class SpeedSource(Fmi2Slave):
    author = "hbm-core developers"
    description = ("Shaft speed source: a ramp from speed_start to speed_end between ramp_start and ramp_end [s]; "
                   "the output speed is the value at the communication point")
    license = "MIT"
    version = "1.0"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=1.0, step_size=1e-4)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.speed_start, self.speed_end, self.ramp_start, self.ramp_end = 100.0, 100.0, 0.0, 1.0
        self._t = 0.0
        for name, desc in (("speed_start", "speed before the ramp"), ("speed_end", "speed after the ramp"),
                           ("ramp_start", "start of the ramp"), ("ramp_end", "end of the ramp (> ramp_start)")):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                                        description=desc, setter=self._setter(name)))
        self.register_variable(Real("speed", causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                                    initial=Fmi2Initial.calculated, description="shaft speed at the current time",
                                    getter=lambda: self._at(self._t)))

    def _setter(self, name):
        def set_(v):
            v = float(v)
            if v != v or v in (float("inf"), float("-inf")):
                raise SpeedError(f"parameter {name} = {v!r} is invalid: must be finite")
            setattr(self, name, v)
        return set_

    def _at(self, t):
        if not self.ramp_end > self.ramp_start:
            raise SpeedError(f"ramp_end = {self.ramp_end!r} must be > ramp_start = {self.ramp_start!r}")
        a = min(1.0, max(0.0, (t - self.ramp_start) / (self.ramp_end - self.ramp_start)))
        return self.speed_start + (self.speed_end - self.speed_start) * a

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._t = float(start_time or 0.0)

    def do_step(self, current_time, step_size):
        self._t = current_time + step_size
        return True

    def model_interface(self):
        units = {n: ("rad/s" if "speed" in n else "s") for n in ("speed_start", "speed_end", "ramp_start",
                                                                   "ramp_end", "speed")}
        return {"units": units, "output_dependencies": {"speed": []},
                "initial_dependencies": {"speed": ["speed_start", "speed_end", "ramp_start", "ramp_end"]}}
