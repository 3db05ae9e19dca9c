"""Numerical core of the ``FlexibleRobot`` FMU (no pythonfmu import): MODEL.md §1."""

from .dynamics import ArmParameters, FlexibleArm
from .mode_shape import BETA_1, ModeShape
from .plant import (OUTPUT_NAMES, FlexibleRobotPlant, InitialState, IntegrationSettings,
                    NoiseParameters, PlantDivergedError, SensorFaults, TorqueOffset)

__all__ = ["ArmParameters", "FlexibleArm", "BETA_1", "ModeShape", "OUTPUT_NAMES",
           "FlexibleRobotPlant", "InitialState", "IntegrationSettings", "NoiseParameters", "PlantDivergedError",
           "SensorFaults", "TorqueOffset"]
