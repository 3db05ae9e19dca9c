"""The rigid-link model of the two-link arm (no pythonfmu): the Estimator's and the
Controller's model of the plant (its M and h are the FlexibleRobot's with q1 = q2 = 0),
and the rigid kinematics the controller works in."""

from .dynamics import START_ANGLES, RigidArm, RigidArmParameters
from .kinematics import PlanarKinematics, wrap_angle

__all__ = ["START_ANGLES", "RigidArm", "RigidArmParameters", "PlanarKinematics", "wrap_angle"]
