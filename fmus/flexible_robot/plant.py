"""The plant as the FMU simulates it: the arm, its noise sources and its outputs."""

from dataclasses import dataclass, fields
import math

import numpy as np

from .dynamics import ArmParameters, FlexibleArm
from ..shared.model_parameters import finite, non_negative, parameter, positive
from ..shared.rigid_arm import START_ANGLES

#: Output order of :meth:`FlexibleRobotPlant.outputs` (the FMU's output variables).
OUTPUT_NAMES = (
    "theta1", "theta2", "dtheta1", "dtheta2", "q1", "q2", "dq1", "dq2",
    "delta1", "delta2", "x_tip", "y_tip",
    "theta1_meas", "theta2_meas", "dtheta1_meas", "dtheta2_meas",
    "energy",
)

#: Normal draws are taken from the generators this many steps at a time.
_NOISE_BLOCK = 1024

#: The communication step ``sigma_w`` is defined for [s] (MODEL.md §1): over a step h the
#: held disturbance has std ``sigma_w``·√(h₀/h), so its effect does not depend on h.
SIGMA_W_STEP = 1e-3

#: Slack on h/max_step before another internal step is taken: a step computed as a difference
#: of times (1 ms plus a last bit) must not double the work.
_STEP_SLACK = 1e-9


class PlantDivergedError(ArithmeticError):
    """The state became non-finite (or M lost positive definiteness) during a step."""


@dataclass(frozen=True)
class NoiseParameters:
    """Standard deviations of the plant's noise sources and the seed of their generator.

    Attributes
    ----------
    sigma_w : float
        Torque disturbance on each joint, held over a communication step [N·m], for a
        1 ms step (:data:`SIGMA_W_STEP`); scaled by √(h₀/h) for another step h.
    sigma_theta, sigma_omega : float
        Measurement noise on joint angles [rad] and joint rates [rad/s].
    sigma_delta : float
        Noise on the measured tip deflections [m].
    seed : int
        Seed of the generators; the same seed gives a bit-identical run.
    """

    sigma_w: float = parameter(0.5, "N.m", "Std of the torque disturbance on each joint, "
                               "held over a 1 ms communication step (scaled by sqrt(1 ms/h) "
                               "for a step h)", minimum=0.0, tunable=True)
    sigma_theta: float = parameter(2e-3, "rad", "Std of the measurement noise on the joint angles",
                                   minimum=0.0, tunable=True)
    sigma_omega: float = parameter(2e-2, "rad/s", "Std of the measurement noise on the joint rates",
                                   minimum=0.0, tunable=True)
    sigma_delta: float = parameter(0.0, "m", "Std of the noise on the measured tip deflections",
                                   minimum=0.0, tunable=True)
    seed: int = parameter(1, None, "Seed of the noise generators (same seed gives an identical run)",
                          minimum=0)

    def problems(self) -> list[str]:
        """Return one message per invalid parameter (empty when all are valid)."""
        found = non_negative(self, ("sigma_w", "sigma_theta", "sigma_omega", "sigma_delta"))
        if self.seed < 0:
            found.append(f"seed = {self.seed!r} must be >= 0")
        return found


@dataclass(frozen=True)
class SensorFaults:
    """Conditions the adaptive filter is for (MODEL.md §1): a measurement-noise burst and a
    bias step on the measured joint angles.  The defaults leave the measurements untouched.

    Attributes
    ----------
    noise_burst_start, noise_burst_duration : float
        Inside [start, start + duration) [s] ...
    noise_burst_factor : float
        ... the std of the θ and θ̇ measurement noise is multiplied by this (the same draws,
        scaled).
    theta_bias1, theta_bias2 : float
        Constant biases of the measured angles [rad] ...
    bias_start : float
        ... for t ≥ ``bias_start`` [s].
    """

    noise_burst_start: float = parameter(0.0, "s", "Start of the measurement-noise burst")
    noise_burst_duration: float = parameter(0.0, "s", "Duration of the measurement-noise burst "
                                            "(0: none)", minimum=0.0)
    noise_burst_factor: float = parameter(1.0, "1", "Factor on sigma_theta and sigma_omega "
                                          "inside the burst", minimum=0.0)
    theta_bias1: float = parameter(0.0, "rad", "Bias of the measured theta1 from bias_start")
    theta_bias2: float = parameter(0.0, "rad", "Bias of the measured theta2 from bias_start")
    bias_start: float = parameter(0.0, "s", "Time the angle biases start")

    def problems(self) -> list[str]:
        """Return one message per invalid parameter (empty when all are valid)."""
        return (non_negative(self, ("noise_burst_duration", "noise_burst_factor"))
                + finite(self, ("noise_burst_start", "theta_bias1", "theta_bias2", "bias_start")))

    def in_burst(self, time: float) -> bool:
        """Whether ``time`` [s] is inside the noise burst."""
        return self.noise_burst_start <= time < self.noise_burst_start + self.noise_burst_duration

    def biased(self, time: float) -> bool:
        """Whether the angles carry a (non-zero) bias at ``time`` [s]."""
        return time >= self.bias_start and (self.theta_bias1 != 0.0 or self.theta_bias2 != 0.0)


@dataclass(frozen=True)
class TorqueOffset:
    """An unmodelled actuator torque, the condition a fading-memory filter is for: a constant
    torque added to each joint's disturbance over every communication step that starts at or
    after ``offset_start``.  The estimator's model does not know it; the defaults add nothing.

    Attributes
    ----------
    tau_offset1, tau_offset2 : float
        The constant torques at joints 1 and 2 [N·m] ...
    offset_start : float
        ... from this time on [s].
    """

    tau_offset1: float = parameter(0.0, "N.m", "Constant torque added at joint 1 from "
                                   "offset_start (unknown to the estimator)")
    tau_offset2: float = parameter(0.0, "N.m", "Constant torque added at joint 2 from "
                                   "offset_start (unknown to the estimator)")
    offset_start: float = parameter(0.0, "s", "Time the torque offsets start")

    def problems(self) -> list[str]:
        """Return one message per non-finite value (empty when all are finite)."""
        return finite(self, ("tau_offset1", "tau_offset2", "offset_start"))

    def active(self, time: float) -> bool:
        """Whether a step starting at ``time`` [s] carries a (non-zero) offset."""
        return time >= self.offset_start and (self.tau_offset1 != 0.0 or self.tau_offset2 != 0.0)


@dataclass(frozen=True)
class InitialState:
    """Initial state; the default angles put the tip at the square's start corner (6.3, −6.3).

    Attributes
    ----------
    theta1_0, theta2_0 : float
        Joint angles [rad] (elbow-up branch of the inverse kinematics).
    q1_0, q2_0 : float
        Modal amplitudes [-].
    dtheta1_0, dtheta2_0, dq1_0, dq2_0 : float
        Their rates [rad/s], [1/s].
    """

    theta1_0: float = parameter(START_ANGLES[0], "rad", "Initial absolute angle of link 1")
    theta2_0: float = parameter(START_ANGLES[1], "rad",
                                "Initial angle of link 2 relative to link 1's tip tangent")
    q1_0: float = parameter(0.0, "1", "Initial modal amplitude of link 1")
    q2_0: float = parameter(0.0, "1", "Initial modal amplitude of link 2")
    dtheta1_0: float = parameter(0.0, "rad/s", "Initial rate of theta1")
    dtheta2_0: float = parameter(0.0, "rad/s", "Initial rate of theta2")
    dq1_0: float = parameter(0.0, "1/s", "Initial rate of q1")
    dq2_0: float = parameter(0.0, "1/s", "Initial rate of q2")

    def as_state(self) -> tuple:
        """The state tuple ``(theta1, theta2, q1, q2, dtheta1, dtheta2, dq1, dq2)``."""
        return tuple(float(getattr(self, f.name)) for f in fields(self))

    def problems(self) -> list[str]:
        """Return one message per non-finite value (empty when all are finite)."""
        return finite(self, [f.name for f in fields(self)])


@dataclass(frozen=True)
class IntegrationSettings:
    """How finely the plant integrates a communication step: in
    max(``substeps``, ⌈h / ``max_step``⌉) RK4 steps of equal length."""

    substeps: int = parameter(1, None, "Least number of RK4 steps per communication step",
                              minimum=1)
    max_step: float = parameter(1e-3, "s", "Longest RK4 step: a communication step h is cut "
                                "into at least ceil(h/max_step) steps", minimum=0.0)
    max_substeps: int = parameter(100_000, None, "Most RK4 steps per communication step: a "
                                  "longer step is refused (the default, 100 s at max_step)",
                                  minimum=1)

    def problems(self) -> list[str]:
        """Return one message per invalid setting (empty when all are valid)."""
        found = [] if self.substeps >= 1 else [f"substeps = {self.substeps!r} must be >= 1"]
        if self.max_substeps < max(self.substeps, 1):
            found.append(f"max_substeps = {self.max_substeps!r} must be >= 1 and >= substeps "
                         f"= {self.substeps!r}")
        return found + positive(self, ("max_step",))

    def steps(self, step_size: float) -> int:
        """The number of RK4 steps over a communication step of ``step_size`` [s]."""
        return max(self.substeps, math.ceil(step_size / self.max_step - _STEP_SLACK))

    def step_problem(self, step_size: float) -> str | None:
        """Why a communication step of ``step_size`` [s] is refused (None: it is not): it
        would take more than ``max_substeps`` RK4 steps (an hour's step at 1 ms would keep
        the importer waiting for a minute)."""
        if step_size / self.max_step - _STEP_SLACK > self.max_substeps:
            return (f"communicationStepSize = {step_size!r} s would take "
                    f"{math.ceil(step_size / self.max_step - _STEP_SLACK)} RK4 steps of at most "
                    f"max_step = {self.max_step!r} s, more than max_substeps = "
                    f"{self.max_substeps!r}")
        return None


class _NormalStream:
    """Standard normal vectors of a fixed width, drawn in blocks from one generator."""

    def __init__(self, generator: np.random.Generator, width: int):
        self._generator = generator
        self._width = width
        self._block = ()
        self._next = 0

    def draw(self):
        if self._next == len(self._block):
            self._block = self._generator.standard_normal((_NOISE_BLOCK, self._width)).tolist()
            self._next = 0
        row = self._block[self._next]
        self._next += 1
        return row

    def get_state(self) -> dict:
        """The generator's state and the draws of the current block not yet used."""
        return {"generator": self._generator.bit_generator.state,
                "unused": [list(row) for row in self._block[self._next:]]}

    def set_state(self, state: dict):
        self._generator.bit_generator.state = state["generator"]
        self._block = [list(row) for row in state["unused"]]
        self._next = 0


class FlexibleRobotPlant:
    """The flexible arm integrated by fixed-step RK4, with process and measurement noise.

    The torque disturbance w ~ N(0, σ² I), σ = σw·√(h₀/h) (h₀ = :data:`SIGMA_W_STEP`), is
    drawn once per communication step h and held over it; each communication point gets
    fresh measurement noise.  The two sources come
    from independent child generators of ``numpy.random.SeedSequence(seed)``; the standard
    deviations only scale the draws, so runs that differ only in a σ share their noise.

    Parameters
    ----------
    arm : ArmParameters
    noise : NoiseParameters
    initial_state : InitialState
    integration : IntegrationSettings
        How many RK4 steps a communication step takes.
    faults : SensorFaults
        Noise burst and angle biases (none by default).
    start_time : float
        Time of the initial state [s] (the faults are scheduled in time).
    offset : TorqueOffset
        A constant torque on the joints from a time on (none by default).
    """

    def __init__(self, arm: ArmParameters = ArmParameters(), noise: NoiseParameters = NoiseParameters(),
                 initial_state: InitialState = InitialState(),
                 integration: IntegrationSettings = IntegrationSettings(),
                 faults: SensorFaults = SensorFaults(), start_time: float = 0.0,
                 offset: TorqueOffset = TorqueOffset()):
        self.arm = FlexibleArm(arm)
        #: The noise levels (replaced whole when a tunable level changes).
        self.noise = noise
        self.integration = integration
        self.faults = faults
        self.offset = offset
        #: The time the outputs belong to [s].
        self.time = start_time
        self.state = initial_state.as_state()
        process, measurement = (np.random.default_rng(s)
                                for s in np.random.SeedSequence(noise.seed).spawn(2))
        self._process_noise = _NormalStream(process, 2)
        self._measurement_noise = _NormalStream(measurement, 6)
        self._outputs = self._compute_outputs()

    def outputs(self) -> tuple:
        """Current outputs, in the order of :data:`OUTPUT_NAMES`."""
        return self._outputs

    def step(self, tau1: float, tau2: float, step_size: float, end_time: float | None = None):
        """Advance one communication step of ``step_size`` [s] with the torques held.

        ``end_time`` is the time reached (default: :attr:`time` + ``step_size``); a master's
        own time arithmetic (t0 + k·h) decides when the faults begin.

        Raises
        ------
        PlantDivergedError
            If the state becomes non-finite; the plant keeps its state before the step.
        """
        w1, w2 = self._process_noise.draw()
        sigma_w = self.noise.sigma_w * math.sqrt(SIGMA_W_STEP / step_size)
        t1, t2 = tau1 + sigma_w * w1, tau2 + sigma_w * w2
        if self.offset.active(self.time):
            t1, t2 = t1 + self.offset.tau_offset1, t2 + self.offset.tau_offset2
        steps = self.integration.steps(step_size)
        h = step_size / steps
        x = self.state
        try:
            for _ in range(steps):
                x = self.arm.rk4_step(x, t1, t2, h)
            finite = all(map(math.isfinite, x))
        except (ValueError, OverflowError, ZeroDivisionError):  # e.g. M no longer definite
            finite = False
        if not finite:
            start = ", ".join(f"{v:.6g}" for v in self.state)
            raise PlantDivergedError(
                "the state diverged: integrating from (theta1, theta2, q1, q2, dtheta1, "
                f"dtheta2, dq1, dq2) = ({start}) with tau = ({tau1:.6g}, {tau2:.6g}) N.m "
                "gave a non-finite state")
        self.state = x
        self.time = self.time + step_size if end_time is None else end_time
        self._outputs = self._compute_outputs()

    def get_state(self) -> dict:
        """The dynamic state (JSON data): arm state, outputs, both noise streams."""
        return {"state": list(self.state), "time": self.time, "outputs": list(self._outputs),
                "process_noise": self._process_noise.get_state(),
                "measurement_noise": self._measurement_noise.get_state()}

    def set_state(self, state: dict):
        """Restore what :meth:`get_state` returned."""
        self.state = tuple(state["state"])
        self.time = state["time"]
        self._outputs = tuple(state["outputs"])
        self._process_noise.set_state(state["process_noise"])
        self._measurement_noise.set_state(state["measurement_noise"])

    def _compute_outputs(self) -> tuple:
        x = self.state
        th1, th2, q1, q2, dth1, dth2, dq1, dq2 = x
        n = self.noise
        v = self._measurement_noise.draw()
        delta1, delta2 = self.arm.tip_deflections(q1, q2)
        x_tip, y_tip = self.arm.end_effector(x[:4])
        sigma_theta, sigma_omega = n.sigma_theta, n.sigma_omega
        faults = self.faults
        if faults.in_burst(self.time):
            sigma_theta *= faults.noise_burst_factor
            sigma_omega *= faults.noise_burst_factor
        theta1_meas, theta2_meas = th1 + sigma_theta * v[0], th2 + sigma_theta * v[1]
        if faults.biased(self.time):
            theta1_meas += faults.theta_bias1
            theta2_meas += faults.theta_bias2
        return (
            th1, th2, dth1, dth2, q1, q2, dq1, dq2,
            delta1 + n.sigma_delta * v[4], delta2 + n.sigma_delta * v[5],
            x_tip, y_tip,
            theta1_meas, theta2_meas,
            dth1 + sigma_omega * v[2], dth2 + sigma_omega * v[3],
            self.arm.energy_of_state(x),
        )
