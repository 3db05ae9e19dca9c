"""What the conformance harness needs to know of each FMU.

Every FMU the project builds has one :class:`ConformanceCase` here; the harness in
``test_conformance.py`` runs the same checks on each.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from flexible_robot_cosim.orchestrator.packaging.fmu_build import FMU_SOURCES

from .independent.controller import controller_outputs
from .independent.estimator import estimator_outputs
from .independent.plant import plant_outputs
from .independent.trajectory import square_outputs


@dataclass(frozen=True)
class ConformanceCase:
    """One FMU under test.

    Attributes
    ----------
    model : str
        Model name, a key of ``FMU_SOURCES``.
    reference : callable
        ``(times, inputs) -> outputs``: the independent implementation
        (:mod:`tests.conformance.independent`) on the input table of the cross-check pair,
        with the case's start values; ``inputs[k]`` applies at ``times[k]`` and is held
        over ``[times[k], times[k+1]]``; ``outputs[k]`` is the output row at ``times[k]``,
        read after ``inputs[k]`` is set (so it includes any direct feedthrough).
    make_inputs : callable
        ``times -> inputs``: the input table written to ``<Model>_in.csv``.
    bad_parameters : list of (name, value)
        Each one must be refused at initialisation.
    start_values : dict
        Parameters of the cross-check run (the core reference uses the same).
    variant : dict
        Start values that change the outputs: the second instance of the isolation test,
        the run before the reset of the reset test.
    seed_parameter : str or None
        An Integer parameter that selects an independent random stream.
    run_ender : dict
        ``inputs`` and ``parameters`` that make the first step a Discard ending the run,
        and the ``reason`` a later step's message gives.
    tunable : dict
        The parameters declared tunable, in model-description order, each with the start
        values under which a change has an effect.
    quiet : dict
        Start values without noise or input under which the response must not depend on
        the communication step (empty: only finite outputs are checked).
    dependency_step : float
        Relative size of the input perturbations that find the output dependencies; the
        estimator's α and P depend on the largest normalised mean residual only, so each
        measurement must be moved far enough to become it.
    """

    model: str
    reference: Callable
    make_inputs: Callable
    bad_parameters: list = field(default_factory=list)
    start_values: dict = field(default_factory=dict)
    variant: dict = field(default_factory=dict)
    seed_parameter: str | None = None
    run_ender: dict = field(default_factory=dict)
    tunable: dict = field(default_factory=dict)
    quiet: dict = field(default_factory=dict)
    dependency_step: float = 0.05

    def spec(self, fmu, **extra) -> dict:
        """What a clean-room check needs to know of this case (JSON data)."""
        return {"fmu": str(fmu), "input_csv": str(self.input_csv),
                "reference_csv": str(self.reference_csv), "start_values": self.start_values,
                "variant": self.variant, "seed_parameter": self.seed_parameter,
                "run_ender": {"inputs": {}, "parameters": {}, **self.run_ender},
                "tunable": self.tunable, "quiet": self.quiet,
                "dependency_step": self.dependency_step, **extra}

    @property
    def folder(self) -> Path:
        return FMU_SOURCES[self.model].folder

    @property
    def input_csv(self) -> Path:
        return self.folder / f"{self.model}_in.csv"

    @property
    def reference_csv(self) -> Path:
        return self.folder / f"{self.model}_ref.csv"


def _plant_inputs(times):
    """Torques that excite both joints and both modes: steps, a chirp and a reversal."""
    tau1 = np.where(times < 0.25, 20.0, -15.0) + 5.0 * np.sin(2 * np.pi * (2 + 8 * times) * times)
    tau2 = 8.0 * np.sin(2 * np.pi * 3.0 * times) - np.where(times > 0.6, 10.0, 0.0)
    return np.column_stack([tau1, tau2])


def _estimator_inputs(times):
    """Measurements of a smooth motion with pseudo-noise, a 20σ outlier, and torques."""
    rng = np.random.default_rng(20261212)
    theta1 = -0.927295218 + 0.05 * np.sin(2.0 * times)
    theta2 = 0.283794109 + 0.08 * (1.0 - np.cos(3.0 * times))
    rates = np.column_stack([0.1 * np.cos(2.0 * times), 0.24 * np.sin(3.0 * times)])
    noise = rng.standard_normal((len(times), 4)) * [2e-3, 2e-3, 2e-2, 2e-2]
    z = np.column_stack([theta1, theta2, rates]) + noise
    z[400, 2] += 0.4
    torques = np.column_stack([30.0 * np.cos(2.0 * times), -10.0 + 5.0 * np.sin(times)])
    return np.column_stack([z, torques])


CONTROLLER_START = {"fls": True, "lqg": True}


def _controller_inputs(times):
    """The square's reference, estimates near it, and deflections sweeping the FLS universe."""
    reference = square_outputs(times + 9.6)[:, :4]  # around the first corner
    angles = np.column_stack([-0.93 + 0.02 * np.sin(5 * times), 0.28 + 0.03 * np.cos(4 * times)])
    rates = np.column_stack([0.1 * np.cos(5 * times), -0.12 * np.sin(4 * times)])
    deflections = np.column_stack([1.1 * np.sin(7 * times), 0.9 * np.sin(11 * times + 1.0)])
    return np.column_stack([reference, angles, rates, deflections])


CASES = [
    ConformanceCase(
        model="FlexibleRobot",
        reference=lambda times, inputs: plant_outputs(times, inputs),
        make_inputs=_plant_inputs,
        bad_parameters=[("L1", 0.0), ("L2", -4.5), ("EI1", 0.0), ("EI2", -1.0),
                        ("rho1", 0.0), ("rho2", -0.3), ("Ja1", -1.0), ("Ja2", -10.0),
                        ("mh2", -2.0), ("mp", -1.0), ("sigma_w", -0.5),
                        ("sigma_theta", -1e-3), ("sigma_omega", -0.1), ("sigma_delta", -1.0),
                        ("substeps", 0), ("max_substeps", 0), ("L1", float("nan")), ("theta1_0", float("inf")),
                        ("A", 0.0), ("beta", -1.0), ("zeta_s", -0.1), ("seed", -1),
                        ("noise_burst_duration", -1.0), ("noise_burst_factor", -2.0),
                        ("bias_start", float("nan")), ("tau_offset1", float("inf")),
                        ("offset_start", float("nan"))],
        variant={"seed": 7},
        seed_parameter="seed",
        run_ender={"inputs": {"tau1": 1e300}, "reason": "the run is over: the step from t = 0 s "
                   "failed (the state diverged"},
        tunable={"sigma_w": {}, "sigma_theta": {}, "sigma_omega": {}, "sigma_delta": {}},
        quiet={"sigma_w": 0.0, "sigma_theta": 0.0, "sigma_omega": 0.0, "q1_0": 0.05,
               "dtheta2_0": 0.2},
    ),
    ConformanceCase(
        model="Estimator",
        reference=estimator_outputs,
        make_inputs=_estimator_inputs,
        bad_parameters=[("sigma_theta", 0.0), ("sigma_omega", -2e-2), ("p0", 0.0), ("mode", 3),
                        ("alpha_max", 0.9), ("n_scale", 1.5), ("window", 0), ("L1", 0.0),
                        ("rho2", -1.0), ("Ja1", -1.0), ("q_model", -1e-8), ("sigma_w", -0.5),
                        ("theta1_0", float("nan")), ("mh2", -1.0), ("alpha_max", float("inf"))],
        variant={"p0": 1e-3, "mode": 1},
        run_ender={"inputs": {"tau1": 1e308, "tau2": -1e308}, "reason": "the run is over"},
        dependency_step=1.0,
    ),
    ConformanceCase(
        model="FuzzyController",
        reference=lambda times, inputs: controller_outputs(inputs, **CONTROLLER_START),
        make_inputs=_controller_inputs,
        bad_parameters=[("Kp", -1.0), ("Kd", -1.0), ("Ks", -15.0), ("Kn", float("nan")),
                        ("law", 2), ("elbow", 0), ("q_theta", 0.0), ("q_omega", -1.0),
                        ("r_tau", 0.0), ("pid_omega", 0.0), ("pid_zeta", -0.7),
                        ("theta2_0", float("inf")), ("L1", 0.0), ("rho1", -0.3)],
        start_values=CONTROLLER_START,
        variant={"Kp": 300.0, "law": 1},
        run_ender={"parameters": {"Kp": -1.0}, "reason": "refused: invalid parameter Kp = -1.0"},
        tunable={"Kp": {}, "Kd": {}, "Ks": {}, "Kn": {}, "pid_omega": {"law": 1},
                 "pid_zeta": {"law": 1}},
    ),
    ConformanceCase(
        model="SquareTrajectory",
        reference=lambda times, inputs: square_outputs(times),
        make_inputs=lambda times: np.empty((len(times), 0)),
        bad_parameters=[("side", 0.0), ("side", -12.6), ("T_side", 0.0), ("cx", float("nan")),
                        ("t_start", float("inf"))],
        variant={"side": 5.0, "T_side": 3.0},
        run_ender={"parameters": {"side": 0.0}, "reason": "refused: invalid parameter side = 0.0"},
    ),
]
