"""FMI 2.0 Co-Simulation test FMU (pythonfmu): y = a u + b with direct feedthrough (y is computed when read,
from the u last set), for algebraic loops."""
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class Gain(Fmi2Slave):
    author = "glue-dosing harness tests"
    description = "Static gain y = a u + b (direct feedthrough)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.a, self.b, self.u = 1.0, 0.0, 0.0
        self.register_variable(Real("a", causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable))
        self.register_variable(Real("b", causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable))
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output, getter=lambda: self.a * self.u + self.b))

    def do_step(self, current_time, step_size):
        return True
