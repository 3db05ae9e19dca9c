"""The co-simulation slave ``Estimator``: maps MODEL.md §3's variables onto the core."""

from ..shared.fmi_slave_support import SlaveLogic
from .kalman import FilterParameters, PriorEstimate, StateEstimator
from ..shared.rigid_arm import RigidArmParameters

_PARAMETER_GROUPS = (FilterParameters, RigidArmParameters, PriorEstimate)
_MEASUREMENTS = {
    "theta1_meas": ("rad", "Measured theta1"),
    "theta2_meas": ("rad", "Measured theta2"),
    "dtheta1_meas": ("rad/s", "Measured dtheta1"),
    "dtheta2_meas": ("rad/s", "Measured dtheta2"),
}
_OUTPUTS = {
    "theta1_hat": ("rad", "Estimate of theta1"),
    "theta2_hat": ("rad", "Estimate of theta2"),
    "dtheta1_hat": ("rad/s", "Estimate of dtheta1"),
    "dtheta2_hat": ("rad/s", "Estimate of dtheta2"),
    "alpha": ("1", "Fading weight alpha of the FLAEKF (1 for the EKF and for mode 0)"),
    "residual_norm": ("1", "sqrt(r' R^-1 r) of the measurement residual r (0 in mode 0)"),
    "P11": ("rad2", "Posterior variance of theta1 (R11 in mode 0)"),
    "P22": ("rad2", "Posterior variance of theta2 (R22 in mode 0)"),
    "P33": ("rad2/s2", "Posterior variance of dtheta1 (R33 in mode 0)"),
    "P44": ("rad2/s2", "Posterior variance of dtheta2 (R44 in mode 0)"),
}


class Estimator(SlaveLogic):
    """Joint-state estimator of Green & Sasiadek: pass-through, EKF or fuzzy adaptive EKF."""

    description = ("Rigid-link EKF / fuzzy-logic adaptive EKF (FLAEKF) of the joint angles and "
                   "rates from noisy measurements and the applied torques")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for group in _PARAMETER_GROUPS:
            self.add_parameter_group(group)
        for name, (unit, description) in _MEASUREMENTS.items():
            self.add_input(name, 0.0, description, unit, feedthrough=True)
        self.add_input("tau1", 0.0, "Torque applied at joint 1 over the coming step", "N.m")
        self.add_input("tau2", 0.0, "Torque applied at joint 2 over the coming step", "N.m")
        self.add_outputs(_OUTPUTS, depends_on=tuple(_MEASUREMENTS))

    def build_core(self):
        settings, arm, prior = self.parameter_groups(_PARAMETER_GROUPS)
        return StateEstimator(arm, settings, prior)

    def _measurement(self):
        return (self.theta1_meas, self.theta2_meas, self.dtheta1_meas, self.dtheta2_meas)

    def core_outputs(self):
        return self._core.estimate(self._measurement())

    def core_step(self, current_time, step_size):
        self._core.step(self._measurement(), self.tau1, self.tau2, step_size)
