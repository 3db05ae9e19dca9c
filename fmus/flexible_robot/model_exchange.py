"""The Model Exchange model ``FlexibleRobotME``: MODEL.md §1's arm for the importer's solver.

The same Lagrangian as the co-simulation plant (:class:`.dynamics.FlexibleArm`), its eight
states θ₁, θ₂, q₁, q₂, θ̇₁, θ̇₂, q̇₁, q̇₂ and their derivatives exposed to the importer's
integrator, the torques as inputs, and noise-free outputs: the importer's solver has no
place for the co-simulation plant's held disturbance and sampled measurement noise, so
noise belongs to the co-simulation ``FlexibleRobot``.  FMI 3.0 only (pythonfmu3).
"""

from ..shared.fmi_slave_support import SlaveLogic
from ..shared.rigid_arm import START_ANGLES
from .dynamics import ArmParameters, FlexibleArm

#: The states: (name, start, unit, unit of the derivative, description).
_STATES = (
    ("theta1", START_ANGLES[0], "rad", "rad/s", "Absolute angle of link 1"),
    ("theta2", START_ANGLES[1], "rad", "rad/s", "Angle of link 2 relative to link 1's tip tangent"),
    ("q1", 0.0, "1", "1/s", "Modal amplitude of link 1"),
    ("q2", 0.0, "1", "1/s", "Modal amplitude of link 2"),
    ("dtheta1", 0.0, "rad/s", "rad/s2", "Rate of theta1"),
    ("dtheta2", 0.0, "rad/s", "rad/s2", "Rate of theta2"),
    ("dq1", 0.0, "1/s", "1/s2", "Rate of q1"),
    ("dq2", 0.0, "1/s", "1/s2", "Rate of q2"),
)
_OUTPUTS = {
    "delta1": ("m", "Tip deflection of link 1, 2*A*q1 (no noise)"),
    "delta2": ("m", "Tip deflection of link 2, 2*A*q2 (no noise)"),
    "x_tip": ("m", "End-effector x (flexible kinematics)"),
    "y_tip": ("m", "End-effector y (flexible kinematics)"),
    "theta1_meas": ("rad", "Measured theta1 (noise-free: the state)"),
    "theta2_meas": ("rad", "Measured theta2 (noise-free: the state)"),
    "dtheta1_meas": ("rad/s", "Measured dtheta1 (noise-free: the state)"),
    "dtheta2_meas": ("rad/s", "Measured dtheta2 (noise-free: the state)"),
    "energy": ("J", "Mechanical energy T + U of the arm"),
}


class FlexibleRobotME(SlaveLogic):
    """Planar two-link flexible arm as a Model Exchange model (no noise)."""

    description = ("Flexible two-link robot arm for the importer's solver: one assumed "
                   "clamped-free mode per link, exact Lagrangian, eight continuous states")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.add_parameter_group(ArmParameters)
        self.add_input("tau1", 0.0, "Torque applied at joint 1", "N.m")
        self.add_input("tau2", 0.0, "Torque applied at joint 2", "N.m")
        for name, start, unit, derivative_unit, description in _STATES:
            self.add_state(name, start, description, unit, derivative_unit)
        # The outputs are functions of the states: dependencies left undeclared (all knowns).
        self.add_outputs(_OUTPUTS, depends_on=None)

    def build_core(self):
        arm, = self.parameter_groups((ArmParameters,))
        return FlexibleArm(arm)

    def _state(self):
        return tuple(getattr(self, name) for name, *_ in _STATES)

    def core_outputs(self):
        th1, th2, q1, q2, dth1, dth2, _, _ = x = self._state()
        delta1, delta2 = self._core.tip_deflections(q1, q2)
        x_tip, y_tip = self._core.end_effector(x[:4])
        return (delta1, delta2, x_tip, y_tip, th1, th2, dth1, dth2, self._core.energy_of_state(x))

    def core_derivatives(self):
        """(θ̇₁, θ̇₂, q̇₁, q̇₂, θ̈₁, θ̈₂, q̈₁, q̈₂) at the current states and torques."""
        x = self._state()
        accelerations = self._core.acceleration(x[:4], x[4:], (self.tau1, self.tau2))
        return (*x[4:], *accelerations.tolist())

    def core_step(self, current_time, step_size):
        """Model Exchange has no communication step: the importer's solver integrates."""
        raise TypeError("a Model Exchange model is not stepped")
