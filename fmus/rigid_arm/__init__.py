"""The rigid-link model of the two-link arm (no pythonfmu): the Estimator's and the
Controller's model of the plant, equal to the FlexibleRobot's M and h with q1 = q2 = 0."""

from .dynamics import START_ANGLES, RigidArm, RigidArmParameters

__all__ = ["START_ANGLES", "RigidArm", "RigidArmParameters"]
