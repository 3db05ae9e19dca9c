"""PNG plots of a run and the combined figure in the layout of the paper's Fig. 8."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)

from .metrics import DEFLECTIONS, REFERENCE, TIP, TORQUES, tracking_error  # noqa: E402


#: The files :func:`plot_run` writes.
PLOT_FILES = ("path.png", "tracking_error.png", "deflections.png", "torques.png", "adaptation.png")


def _draw_path(axes, recorder, title):
    axes.plot(recorder.column(REFERENCE[0]), recorder.column(REFERENCE[1]), "k--", lw=1,
              label="reference")
    axes.plot(recorder.column(TIP[0]), recorder.column(TIP[1]), "C0", lw=1, label="tip")
    axes.set_aspect("equal")
    axes.set_xlabel("x [m]")
    axes.set_ylabel("y [m]")
    axes.set_title(title, fontsize=9)
    axes.legend(fontsize=7, loc="center")


def _save(figure, path: Path) -> Path:
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path


def plot_run(recorder, folder: Path, title: str) -> list[Path]:
    """Write path.png, tracking_error.png, deflections.png, torques.png, adaptation.png."""
    time = recorder.column("time")
    files = []
    figure, axes = plt.subplots(figsize=(5.5, 5.5))
    _draw_path(axes, recorder, title)
    files.append(_save(figure, folder / "path.png"))

    series = [("tracking_error.png", "tracking error e(t) [m]", [("e", tracking_error(recorder))]),
              ("deflections.png", "tip deflection [m]",
               [(c.split(".")[1], recorder.column(c)) for c in DEFLECTIONS]),
              ("torques.png", "joint torque [N·m]",
               [(c.split(".")[1], recorder.column(c)) for c in TORQUES])]
    for name, label, curves in series:
        figure, axes = plt.subplots(figsize=(7, 3))
        for curve_label, values in curves:
            axes.plot(time, values, lw=0.8, label=curve_label)
        axes.set_xlabel("t [s]")
        axes.set_ylabel(label)
        axes.set_title(title, fontsize=9)
        axes.grid(alpha=0.3)
        axes.legend(fontsize=7)
        files.append(_save(figure, folder / name))

    figure, (top, bottom) = plt.subplots(2, 1, figsize=(7, 4), sharex=True)
    top.plot(time, recorder.column("controller.lambda"), lw=0.8)
    top.set_ylabel("FLS λ")
    bottom.plot(time, recorder.column("estimator.alpha"), lw=0.8, color="C1")
    bottom.set_ylabel("FLAEKF α")
    bottom.set_xlabel("t [s]")
    top.set_title(title, fontsize=9)
    for axes in (top, bottom):
        axes.grid(alpha=0.3)
    files.append(_save(figure, folder / "adaptation.png"))
    return files


def plot_figure_8(recorders: dict, titles: dict, path: Path) -> Path:
    """2×2 end-effector paths, as the paper's Fig. 8 (a)–(d); missing runs stay empty."""
    layout = ["lqg-ekf", "lqg-flaekf", "fls-lqg-ekf", "fls-lqg-flaekf"]
    figure, grid = plt.subplots(2, 2, figsize=(9, 9))
    for scenario, axes in zip(layout, grid.ravel()):
        if scenario in recorders:
            _draw_path(axes, recorders[scenario], f"{scenario}: {titles[scenario]}")
        else:
            axes.set_title(f"{scenario}: not run", fontsize=9)
            axes.axis("off")
    return _save(figure, path)
