"""The co-simulation slave ``FuzzyController``: maps MODEL.md §4's variables onto the core."""

from ..shared.fmi_slave_support import SlaveLogic
from .control_law import INPUT_NAMES, ControllerParameters, FuzzyController as Law
from ..shared.rigid_arm import RigidArmParameters

_INPUTS = {
    "x_ref": ("m", "Reference x of the end effector"),
    "y_ref": ("m", "Reference y of the end effector"),
    "vx_ref": ("m/s", "Reference x velocity"),
    "vy_ref": ("m/s", "Reference y velocity"),
    "theta1_hat": ("rad", "Estimated theta1"),
    "theta2_hat": ("rad", "Estimated theta2"),
    "dtheta1_hat": ("rad/s", "Estimated dtheta1"),
    "dtheta2_hat": ("rad/s", "Estimated dtheta2"),
    "delta1": ("m", "Tip deflection of link 1"),
    "delta2": ("m", "Tip deflection of link 2"),
}
#: Outputs: (unit, description, the inputs each depends on at the same instant).
_OUTPUTS = {
    "tau1": ("N.m", "Torque command of joint 1", INPUT_NAMES),
    "tau2": ("N.m", "Torque command of joint 2", INPUT_NAMES),
    "lambda": ("1", "FLS output lambda(Kn*delta1, Kn*delta2) (applied only when fls is true)",
               ("delta1", "delta2")),
    "ex": ("m", "x tracking error of the rigid kinematics, x_ref - fk(theta_hat)",
           ("x_ref", "theta1_hat", "theta2_hat")),
    "ey": ("m", "y tracking error of the rigid kinematics, y_ref - fk(theta_hat)",
           ("y_ref", "theta1_hat", "theta2_hat")),
}
_PARAMETER_GROUPS = (ControllerParameters, RigidArmParameters)


class FuzzyController(SlaveLogic):
    """Jacobian-transpose PD with fuzzy vibration suppression and an LQG term (or a joint PID)."""

    description = ("Jacobian-transpose PD / joint PID control of the flexible arm's tip, with "
                   "fuzzy vibration suppression (FLS) and an LQG regulator term")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for group in _PARAMETER_GROUPS:
            self.add_parameter_group(group)
        for name in INPUT_NAMES:
            unit, description = _INPUTS[name]
            self.add_input(name, 0.0, description, unit, feedthrough=True)
        for name, (unit, description, depends_on) in _OUTPUTS.items():
            self.add_output(name, description, unit, depends_on)

    def build_core(self):
        params, arm = self.parameter_groups(_PARAMETER_GROUPS)
        return Law(arm, params)

    def _inputs(self):
        return tuple(getattr(self, name) for name in INPUT_NAMES)

    def core_outputs(self):
        return self._core.outputs(self._inputs())

    def core_step(self, current_time, step_size):
        self._core.step(self._inputs(), step_size)

    def retune_core(self):
        """The gains are tunable: the outputs after the next step use the new ones."""
        if self._core is not None:
            self._core.retune(self.parameter_group(ControllerParameters))
