"""FMI 2.0 Co-Simulation test FMU (pythonfmu): a stair counter of every type that ends the simulation itself.

At each step: count += 1, x += gain * dt, flag = count is odd, label = "n<count>"; once count reaches
limit, fmi2DoStep returns fmi2Discard with fmi2Terminated (pythonfmu's do_step returning False)."""
from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String


class Stair(Fmi2Slave):
    author = "glue-dosing harness tests"
    description = "Stair counter of every FMI 2.0 type, stops at its last stair"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.limit, self.count, self.gain, self.x = 1000000, 0, 1.0, 0.0
        self.flag, self.label, self.prefix = False, "start", "n"
        self.register_variable(Integer("limit", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
        self.register_variable(String("prefix", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
        self.register_variable(Real("gain", causality=Fmi2Causality.input))
        self.register_variable(Integer("count", causality=Fmi2Causality.output, variability=Fmi2Variability.discrete))
        self.register_variable(Real("x", causality=Fmi2Causality.output))
        self.register_variable(Boolean("flag", causality=Fmi2Causality.output, variability=Fmi2Variability.discrete))
        self.register_variable(String("label", causality=Fmi2Causality.output, variability=Fmi2Variability.discrete))

    def do_step(self, current_time, step_size):
        if self.count >= self.limit:
            return False
        self.count += 1
        self.x += self.gain * step_size
        self.flag = self.count % 2 == 1
        self.label = f"{self.prefix}{self.count}"
        return True
