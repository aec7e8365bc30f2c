"""FMI 2.0 Co-Simulation test FMU (pythonfmu): inputs of every type, outputs computed from them at each step:
n_out = 2 n_in, r_out = 3 r_in, b_out = not b_in, s_out = s_in + "!". DefaultExperiment 0 .. 0.5 s, step 0.05."""
from pythonfmu import Boolean, DefaultExperiment, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String


class Echo(Fmi2Slave):
    author = "glue-dosing harness tests"
    description = "Echo of every FMI 2.0 type"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=0.5, step_size=0.05)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.n_in, self.r_in, self.b_in, self.s_in = 0, 0.0, False, ""
        self.n_out, self.r_out, self.b_out, self.s_out = 0, 0.0, True, "!"
        disc = Fmi2Variability.discrete
        self.register_variable(Integer("n_in", causality=Fmi2Causality.input, variability=disc))
        self.register_variable(Real("r_in", causality=Fmi2Causality.input))
        self.register_variable(Boolean("b_in", causality=Fmi2Causality.input, variability=disc))
        self.register_variable(String("s_in", causality=Fmi2Causality.input, variability=disc))
        self.register_variable(Integer("n_out", causality=Fmi2Causality.output, variability=disc))
        self.register_variable(Real("r_out", causality=Fmi2Causality.output))
        self.register_variable(Boolean("b_out", causality=Fmi2Causality.output, variability=disc))
        self.register_variable(String("s_out", causality=Fmi2Causality.output, variability=disc))

    def do_step(self, current_time, step_size):
        self.n_out, self.r_out = 2 * self.n_in, 3.0 * self.r_in
        self.b_out, self.s_out = not self.b_in, self.s_in + "!"
        return True
