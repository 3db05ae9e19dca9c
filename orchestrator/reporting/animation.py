"""``cosim animate``: the arm of a run, from its ``results.csv``, as a GIF.

Both links are drawn along their assumed mode shape (MODEL.md §1's kinematics:
p₁(x) = R(θ₁)[x, K φ₁(x)q₁], p₂(x) = p₁(L₁) + R(θ₁ + θ₂ + φ₁′(L₁)q₁)[x, K φ₂(x)q₂]) with the
transverse deflections magnified K = ``exaggerate`` times (the joint angles, the elbow's
slope included, are the true ones, so the drawn tip is off the true one by about K times the
deflections), over the reference square and the true tip's trace so far; the frame shows
the time, λ and α.  Frames are taken every 1/``fps`` s of simulated
time, so the GIF plays in real time; written with matplotlib's Pillow writer.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from ...fmus.flexible_robot.mode_shape import ModeShape

#: Columns the animation reads.
COLUMNS = ("time", "plant.theta1", "plant.theta2", "plant.q1", "plant.q2", "plant.x_tip",
           "plant.y_tip", "trajectory.x_ref", "trajectory.y_ref", "controller.lambda",
           "estimator.alpha")
LINK_LENGTHS = (4.5, 4.5)
POINTS = 40


def read_run(results: Path) -> dict:
    """The animation's columns of ``results`` (a ``results.csv``) as arrays.

    Raises
    ------
    ValueError
        If a column is missing or the file holds no row.
    """
    if not Path(results).is_file():
        raise ValueError(f"{results} does not exist: give a scenario's results folder "
                         "(OUT/<scenario>) of 'cosim run'")
    with open(results, encoding="utf-8") as stream:
        reader = csv.reader(stream)
        header = next(reader, None)
        rows = [list(map(float, row)) for row in reader]
    missing = [c for c in COLUMNS if header is None or c not in header]
    if missing or not rows:
        raise ValueError(f"{results}: not a run's results.csv "
                         f"({'missing ' + ', '.join(missing) if missing else 'no row'})")
    table = np.array(rows)
    return {name: table[:, header.index(name)] for name in COLUMNS}


def arm_points(theta1, theta2, q1, q2, exaggerate=1.0, lengths=LINK_LENGTHS):
    """(x, y) of ``POINTS`` points along each link, deflections magnified ``exaggerate``×."""
    shapes = [ModeShape(length) for length in lengths]
    x1 = np.linspace(0.0, lengths[0], POINTS)
    x2 = np.linspace(0.0, lengths[1], POINTS)
    w1, w2 = exaggerate * q1 * shapes[0].value(x1), exaggerate * q2 * shapes[1].value(x2)
    c1, s1 = np.cos(theta1), np.sin(theta1)
    link1 = np.array([c1 * x1 - s1 * w1, s1 * x1 + c1 * w1])
    root = theta1 + theta2 + q1 * float(shapes[0].slope(lengths[0]))
    c2, s2 = np.cos(root), np.sin(root)
    link2 = link1[:, -1:] + np.array([c2 * x2 - s2 * w2, s2 * x2 + c2 * w2])
    return link1, link2


def animate(results: Path, out: Path, fps: float = 20.0, exaggerate: float = 10.0) -> Path:
    """Write the GIF of the run in ``results`` (a ``results.csv``) to ``out``; its path."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation, PillowWriter

    if not (fps > 0 and exaggerate > 0):
        raise ValueError(f"--fps {fps} and --exaggerate {exaggerate}: both must be > 0")
    run = read_run(results)
    times = run["time"]
    frame_times = np.arange(times[0], times[-1] + 0.5 / fps, 1.0 / fps)
    frames = np.searchsorted(times, frame_times - 1e-9).clip(0, len(times) - 1)
    figure, axes = plt.subplots(figsize=(6, 6), dpi=80)
    axes.set_aspect("equal")
    reach = sum(LINK_LENGTHS) * 1.05
    axes.set_xlim(-reach, reach)
    axes.set_ylim(-reach, reach)
    axes.plot(run["trajectory.x_ref"], run["trajectory.y_ref"], color="0.8", lw=1,
              label="reference")
    trace, = axes.plot([], [], color="tab:blue", lw=1, label="tip")
    links = [axes.plot([], [], lw=3, color=color)[0] for color in ("tab:orange", "tab:green")]
    label = axes.text(0.02, 0.97, "", transform=axes.transAxes, va="top", family="monospace")
    axes.set_title(f"deflections x{exaggerate:g}")
    axes.legend(loc="lower right")

    def draw(k):
        i = frames[k]
        for line, points in zip(links, arm_points(run["plant.theta1"][i], run["plant.theta2"][i],
                                                  run["plant.q1"][i], run["plant.q2"][i],
                                                  exaggerate)):
            line.set_data(*points)
        trace.set_data(run["plant.x_tip"][:i + 1], run["plant.y_tip"][:i + 1])
        label.set_text(f"t = {times[i]:6.2f} s\nλ = {run['controller.lambda'][i]:.3f}\n"
                       f"α = {run['estimator.alpha'][i]:.3f}")
        return (*links, trace, label)

    out.parent.mkdir(parents=True, exist_ok=True)
    FuncAnimation(figure, draw, frames=len(frames), blit=True).save(
        str(out), writer=PillowWriter(fps=fps))
    plt.close(figure)
    return out
