"""The co-simulation slave ``FlexibleRobot``: maps MODEL.md §1's variables onto the core."""

from ..shared.fmi_slave_support import SlaveLogic
from .dynamics import ArmParameters
from .plant import (FlexibleRobotPlant, InitialState, IntegrationSettings, NoiseParameters,
                    SensorFaults, TorqueOffset)

_PARAMETER_GROUPS = (ArmParameters, NoiseParameters, SensorFaults, TorqueOffset, InitialState,
                     IntegrationSettings)
_OUTPUTS = {
    "theta1": ("rad", "True absolute angle of link 1"),
    "theta2": ("rad", "True angle of link 2 relative to link 1's tip tangent"),
    "dtheta1": ("rad/s", "True rate of theta1"),
    "dtheta2": ("rad/s", "True rate of theta2"),
    "q1": ("1", "Modal amplitude of link 1"),
    "q2": ("1", "Modal amplitude of link 2"),
    "dq1": ("1/s", "Rate of q1"),
    "dq2": ("1/s", "Rate of q2"),
    "delta1": ("m", "Measured tip deflection of link 1 (2*A*q1 plus deflection noise)"),
    "delta2": ("m", "Measured tip deflection of link 2 (2*A*q2 plus deflection noise)"),
    "x_tip": ("m", "True end-effector x (flexible kinematics)"),
    "y_tip": ("m", "True end-effector y (flexible kinematics)"),
    "theta1_meas": ("rad", "Measured theta1 (with measurement noise)"),
    "theta2_meas": ("rad", "Measured theta2 (with measurement noise)"),
    "dtheta1_meas": ("rad/s", "Measured dtheta1 (with measurement noise)"),
    "dtheta2_meas": ("rad/s", "Measured dtheta2 (with measurement noise)"),
    "energy": ("J", "Mechanical energy T + U of the arm"),
}


class FlexibleRobot(SlaveLogic):
    """Planar two-link flexible arm on a stationary spacecraft (Green & Sasiadek)."""

    description = "Flexible two-link robot arm: one assumed clamped-free mode per link, exact Lagrangian, RK4"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for group in _PARAMETER_GROUPS:
            self.add_parameter_group(group)
        self.add_input("tau1", 0.0, "Torque applied at joint 1", "N.m")
        self.add_input("tau2", 0.0, "Torque applied at joint 2", "N.m")
        self.add_outputs(_OUTPUTS, depends_on=())

    def build_core(self):
        arm, noise, faults, offset, initial_state, integration = self.parameter_groups(
            _PARAMETER_GROUPS)
        return FlexibleRobotPlant(arm, noise, initial_state, integration, faults, self.time,
                                  offset)

    def core_outputs(self):
        return self._core.outputs()

    def core_step_problem(self, step_size):
        return self._core.integration.step_problem(step_size)

    def core_step(self, current_time, step_size):
        self._core.step(self.tau1, self.tau2, step_size, current_time + step_size)

    def retune_core(self):
        """The noise levels are tunable: the next step draws with the new ones."""
        if self._core is not None:
            self._core.noise = self.parameter_group(NoiseParameters)
