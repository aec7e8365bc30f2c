"""FMI 3.0 Co-Simulation test FMU (pythonfmu3): the stair counter of Stair.py in FMI 3.0 types (Int32 count,
UInt64 big = count * 2**40, Float64 x, Boolean flag, String label, Int64 input k, Float64 array
powers[3] = count, count**2, count**3); once count reaches limit,
fmi3DoStep sets terminateSimulation. (No Enumeration: pythonfmu3 0.3.4's fmi3GetInt64 fails on one.)"""
import numpy as np
from pythonfmu3 import (Boolean, Dimension, Float64, Fmi3Causality, Fmi3Slave, Fmi3StepResult, Fmi3Variability, Int32, Int64,
                        String, UInt64)


class Stair3(Fmi3Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.author = "glue-dosing harness tests"
        self.description = "Stair counter of FMI 3.0 types, requests termination at its last stair"
        self.limit, self.count, self.big, self.k = 1000000, 0, 0, 1
        self.gain, self.x, self.flag, self.label, self.time = 1.0, 0.0, False, "start", 0.0
        self.powers = np.zeros(3)
        disc, fixed = Fmi3Variability.discrete, Fmi3Variability.fixed
        self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous))
        self.register_variable(Int32("limit", causality=Fmi3Causality.parameter, variability=fixed, start=1000000))
        self.register_variable(Float64("gain", causality=Fmi3Causality.input, start=1.0))
        self.register_variable(Int64("k", causality=Fmi3Causality.input, variability=disc, start=1))
        self.register_variable(Int32("count", causality=Fmi3Causality.output, variability=disc))
        self.register_variable(UInt64("big", causality=Fmi3Causality.output, variability=disc))
        self.register_variable(Float64("x", causality=Fmi3Causality.output))
        self.register_variable(Boolean("flag", causality=Fmi3Causality.output, variability=disc))
        self.register_variable(String("label", causality=Fmi3Causality.output, variability=disc))
        self.register_variable(Float64("powers", causality=Fmi3Causality.output, variability=disc,
                                       dimensions=[Dimension(start="3")]))

    def do_step(self, current_time, step_size):
        if self.count >= self.limit:
            return Fmi3StepResult(terminateSimulation=True)
        self.time = current_time + step_size
        self.count += self.k
        self.big = self.count * 2 ** 40
        self.x += self.gain * step_size
        self.flag = self.count % 2 == 1
        self.label = f"n{self.count}"
        self.powers = np.array([self.count, self.count ** 2, self.count ** 3], dtype=float)
        return Fmi3StepResult()
