"""The square reference (MODEL.md §2)."""

import numpy as np
import pytest

from flexible_robot_cosim.fmus.square_trajectory import SquareParameters, SquarePath
from flexible_robot_cosim.orchestrator.checking.fmu_probes.instance import open_instance


CORNERS = [(6.3, -6.3), (6.3, 6.3), (-6.3, 6.3), (-6.3, -6.3), (6.3, -6.3)]


@pytest.mark.numerics
def test_corners_at_every_ten_seconds_at_rest():
    path = SquarePath()
    for k, corner in enumerate(CORNERS):
        x, y, vx, vy, ax, ay = path.at(10.0 * k)
        assert (x, y) == pytest.approx(corner, abs=1e-12)
        assert (vx, vy, ax, ay) == pytest.approx((0.0,) * 4, abs=1e-12)


@pytest.mark.numerics
def test_velocity_and_acceleration_are_the_derivatives_of_position():
    path = SquarePath(SquareParameters(side=5.0, cx=1.0, cy=-2.0, T_side=3.0))
    h = 1e-5
    for t in np.random.default_rng(0).uniform(0.01, 11.99, 200):
        if min(abs(t - 3.0 * k) for k in range(5)) < 1e-3:
            continue
        before, now, after = path.at(t - h), path.at(t), path.at(t + h)
        velocity = (np.array(after[:2]) - np.array(before[:2])) / (2 * h)
        acceleration = (np.array(after[2:4]) - np.array(before[2:4])) / (2 * h)
        np.testing.assert_allclose(now[2:4], velocity, atol=1e-6)
        np.testing.assert_allclose(now[4:6], acceleration, atol=1e-5)


@pytest.mark.numerics
def test_peak_speed_is_1_875_side_over_t_side():
    params = SquareParameters(side=12.6, T_side=10.0)
    path = SquarePath(params)
    speeds = [np.hypot(*path.at(t)[2:4]) for t in np.linspace(0.0, 40.0, 40001)]
    assert max(speeds) == pytest.approx(1.875 * params.side / params.T_side, rel=1e-12)


def test_start_corner_is_held_before_the_start_and_after_the_fourth_side():
    path = SquarePath(SquareParameters(t_start=2.0))
    for t in (0.0, 1.9, 42.0, 100.0):
        assert path.at(t) == (6.3, -6.3, 0.0, 0.0, 0.0, 0.0)
    assert path.at(2.0 + 10.0)[:2] == pytest.approx((6.3, 6.3))


def test_counter_clockwise_sides():
    path = SquarePath()
    for k, (vx_sign, vy_sign) in enumerate([(0, 1), (-1, 0), (0, -1), (1, 0)]):
        _, _, vx, vy, _, _ = path.at(10.0 * k + 5.0)
        assert (np.sign(round(vx, 12)), np.sign(round(vy, 12))) == (vx_sign, vy_sign)


def test_fmu_outputs_belong_to_the_communication_point_reached(built_fmus):
    path = SquarePath()
    names = ["x_ref", "y_ref", "vx_ref", "vy_ref", "ax_ref", "ay_ref"]
    with open_instance(built_fmus["SquareTrajectory"], "square") as instance:
        instance.slave.setupExperiment(startTime=9.0)
        instance.slave.enterInitializationMode()
        instance.slave.exitInitializationMode()
        assert instance.get(names) == list(path.at(9.0))
        for k in range(100):
            instance.slave.doStep(9.0 + k * 0.01, 0.01)
        assert instance.get(names) == pytest.approx(path.at(10.0), abs=1e-12)
