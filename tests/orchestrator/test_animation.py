"""``cosim animate`` and ``cosim run --animate``: the arm of a run as a GIF."""

import math

import numpy as np
import pytest
from PIL import Image

from flexible_robot_cosim.orchestrator.cli import main
from flexible_robot_cosim.orchestrator.reporting.animation import arm_points


def test_a_one_second_run_animates_into_one_frame_per_twentieth_of_a_second(ssp_package,
                                                                           tmp_path, capsys):
    assert main(["run", "baseline", "--stop-time", "1", "--ssp", str(ssp_package), "--out",
                 str(tmp_path), "--animate"]) == 0
    gif = tmp_path / "baseline" / "arm.gif"
    with Image.open(gif) as image:
        assert image.n_frames == 21 and image.size == (480, 480)
    assert main(["animate", str(tmp_path / "baseline"), "--fps", "5", "--out",
                 str(tmp_path / "slow.gif")]) == 0
    with Image.open(tmp_path / "slow.gif") as image:
        assert image.n_frames == 6


def test_animate_refuses_a_folder_without_results(tmp_path, capsys):
    assert main(["animate", str(tmp_path)]) == 2
    assert "results.csv" in capsys.readouterr().err


def test_the_drawn_rigid_arm_is_the_rigid_kinematics():
    """q = 0: two straight links; the tip at L₁(cos θ₁, sin θ₁) + L₂(cos θ₁₂, sin θ₁₂)."""
    link1, link2 = arm_points(0.3, 0.5, 0.0, 0.0, exaggerate=10.0)
    tip = (4.5 * math.cos(0.3) + 4.5 * math.cos(0.8), 4.5 * math.sin(0.3) + 4.5 * math.sin(0.8))
    assert link2[:, -1] == pytest.approx(tip, abs=1e-12)
    segments = np.diff(link1, axis=1)  # all along (cos θ₁, sin θ₁): zero 2-D cross product
    assert np.allclose(segments[0] * math.sin(0.3) - segments[1] * math.cos(0.3), 0.0)


def test_deflections_are_magnified_across_the_link_only():
    """The drawn tip deflection of link 1 is K·φ(L)·q = K·2A·q, normal to the link."""
    link1, _ = arm_points(0.0, 0.0, 0.05, 0.0, exaggerate=10.0)
    assert link1[0, -1] == pytest.approx(4.5) and link1[1, -1] == pytest.approx(10 * 0.2 * 0.05)
