"""y' = k u with k = 2, exact for an input held over each step (the cross-check tests' analytic reference)."""
from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Real


class Integrator(Fmi2Slave):
    """An integrator of its input."""

    description = "integrator y' = 2 u"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.k = 2.0
        self.u = 0.0
        self.y = 0.0
        self.register_variable(Real("k", causality=Fmi2Causality.parameter, variability="fixed"))
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output, initial=Fmi2Initial.exact))

    def do_step(self, current_time, step_size):
        self.y += self.k * self.u * step_size
        return True
