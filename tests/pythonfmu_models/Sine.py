"""A sine source as an FMI 2.0 Co-Simulation FMU built by pythonfmu (an exporter this project did not
write), for tests/test_ssp_in.py: y = amplitude sin(2 pi frequency t) at the end of each step."""
import math

from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class Sine(Fmi2Slave):
    author = "glue-dosing tests"
    description = "y = amplitude * sin(2 pi frequency t)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.amplitude = 1.0
        self.frequency = 1.0
        self.y = 0.0
        self.register_variable(Real("amplitude", causality=Fmi2Causality.parameter, variability="tunable"))
        self.register_variable(Real("frequency", causality=Fmi2Causality.parameter, variability="tunable"))
        self.register_variable(Real("y", causality=Fmi2Causality.output))

    def do_step(self, t, dt):
        self.y = self.amplitude * math.sin(2 * math.pi * self.frequency * (t + dt))
        return True
