"""PNG plots of a run and the combined figure in the layout of the paper's Fig. 8.

A single run's master has them drawn by its :mod:`.plot_process`, which imports this
module (and matplotlib) while the master steps.
"""

from __future__ import annotations

import io
from pathlib import Path
import textwrap

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)

from .metrics import DEFLECTIONS, REFERENCE, TIP, TORQUES, tracking_error  # noqa: E402
from .plot_process import PLOT_FILES  # noqa: E402

#: At most about this many points of a tip path are drawn (a 42 s run at 1 ms: every 5th,
#: still 200 points a second, a hundred per period of the arm's first mode, 2 Hz).
PATH_POINTS = 10_000
#: Buckets of a time series drawn: over twice the plots' width in pixels (7 in at 110 dpi).
ENVELOPE_BUCKETS = 2000


def envelope(time: np.ndarray, values: np.ndarray, buckets: int = ENVELOPE_BUCKETS):
    """The points of a time series that a plot of ``buckets`` columns shows (M4 reduction).

    The series is cut into ``buckets`` runs of equal length; of each run the first, lowest,
    highest and last points are kept, in time order (and every point of the remainder).  A
    line through them covers the same pixels as the line through every point, at a fraction
    of the drawing time; a series of at most ``4 * buckets`` points is returned as it is.

    Returns
    -------
    (ndarray, ndarray)
        Time and values of the kept points.
    """
    size = len(time)
    if size <= 4 * buckets:
        return time, values
    length = size // buckets
    whole = length * buckets
    runs = values[:whole].reshape(buckets, length)
    offsets = np.arange(buckets)[:, None] * length
    picked = np.sort(np.column_stack([np.zeros(buckets, dtype=int), runs.argmin(axis=1),
                                      runs.argmax(axis=1), np.full(buckets, length - 1)]), axis=1)
    kept = np.concatenate([(picked + offsets).ravel(), np.arange(whole, size)])
    return time[kept], values[kept]


def _draw_path(axes, recorder, title):
    every = max(1, len(recorder.table) // PATH_POINTS)
    axes.plot(recorder.column(REFERENCE[0])[::every], recorder.column(REFERENCE[1])[::every],
              "k--", lw=1, label="reference")
    axes.plot(recorder.column(TIP[0])[::every], recorder.column(TIP[1])[::every], "C0", lw=1,
              label="tip")
    axes.set_aspect("equal")
    axes.set_xlabel("x [m]")
    axes.set_ylabel("y [m]")
    axes.set_title(title, fontsize=9)
    axes.legend(fontsize=7, loc="center")


#: Fixed margins (fractions of the figure) of each figure size: ``tight_layout`` would find
#: about the same at a third of a run's plotting time.
_MARGINS = {(5.5, 5.5): dict(left=0.15, right=0.97, bottom=0.09, top=0.94),
            (7, 3): dict(left=0.12, right=0.98, bottom=0.16, top=0.90),
            (7, 4): dict(left=0.12, right=0.98, bottom=0.12, top=0.93, hspace=0.12),
            (9, 9): dict(left=0.08, right=0.98, bottom=0.06, top=0.94, wspace=0.25, hspace=0.25)}


def _laid_out(figure):
    """``figure`` with the margins of its size."""
    figure.subplots_adjust(**_MARGINS[tuple(figure.get_size_inches().round(2))])
    return figure


def _write(figure, path: Path) -> Path:
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path


def _save(figure, path: Path) -> Path:
    return _write(_laid_out(figure), path)


def warm_up():
    """Draw a small figure to memory, so that the first real figure finds its fonts and the
    renderer loaded."""
    figure, axes = plt.subplots(figsize=(1, 1))
    axes.plot([0.0, 1.0], lw=0.8, label="λ α θ")
    axes.set_title("e(t) [m]", fontsize=9)
    axes.legend(fontsize=7)
    figure.savefig(io.BytesIO(), format="png", dpi=110)
    plt.close(figure)


def _path_figure(recorder, title):
    figure, axes = plt.subplots(figsize=(5.5, 5.5))
    _draw_path(axes, recorder, title)
    return figure


def _series_figure(label, curves, time, title):
    figure, axes = plt.subplots(figsize=(7, 3))
    for curve_label, values in curves:
        axes.plot(*envelope(time, values), lw=0.8, label=curve_label)
    axes.set_xlabel("t [s]")
    axes.set_ylabel(label)
    axes.set_title(title, fontsize=9)
    axes.grid(alpha=0.3)
    axes.legend(fontsize=7)
    return figure


def _adaptation_figure(recorder, time, title):
    figure, (top, bottom) = plt.subplots(2, 1, figsize=(7, 4), sharex=True)
    top.plot(*envelope(time, recorder.column("controller.lambda")), lw=0.8)
    top.set_ylabel("FLS λ")
    bottom.plot(*envelope(time, recorder.column("estimator.alpha")), lw=0.8, color="C1")
    bottom.set_ylabel("FLAEKF α")
    bottom.set_xlabel("t [s]")
    top.set_title(title, fontsize=9)
    for axes in (top, bottom):
        axes.grid(alpha=0.3)
    return figure


def _run_figure(name, recorder, title):
    time = recorder.column("time")
    if name == "path.png":
        return _path_figure(recorder, title)
    if name == "tracking_error.png":
        return _series_figure("tracking error e(t) [m]", [("e", tracking_error(recorder))],
                              time, title)
    if name == "deflections.png":
        return _series_figure("tip deflection [m]",
                              [(c.split(".")[1], recorder.column(c)) for c in DEFLECTIONS],
                              time, title)
    if name == "torques.png":
        return _series_figure("joint torque [N·m]",
                              [(c.split(".")[1], recorder.column(c)) for c in TORQUES], time,
                              title)
    if name == "adaptation.png":
        return _adaptation_figure(recorder, time, title)
    raise ValueError(f"no figure {name!r} of a run; there are {', '.join(PLOT_FILES)}")


def plot_run(recorder, folder: Path, title: str, names=PLOT_FILES) -> list[Path]:
    """Write figures of ``recorder``'s run into ``folder``.

    Parameters
    ----------
    recorder : MemoryRecorder
        The run's points.
    folder : Path
        Where the PNG files are written.
    title : str
        Each figure's title.
    names : sequence of str
        The figures, of path.png, tracking_error.png, deflections.png, torques.png and
        adaptation.png (:data:`.plot_process.PLOT_FILES`, all by default).

    Returns
    -------
    list of Path
        The files written, in the order of ``names``.
    """
    return [_save(_run_figure(name, recorder, title), folder / name) for name in names]


#: The scenarios of the paper's Fig. 8 (a)–(d), row by row.
FIGURE_8_LAYOUT = ("lqg-ekf", "lqg-flaekf", "fls-lqg-ekf", "fls-lqg-flaekf")
#: Characters of a line of a Fig. 8 panel's title: at fontsize 9, fewer than the 3.6 in of a
#: panel's width holds.
PANEL_TITLE_CHARACTERS = 48


def _panel_title(scenario: str, description: str) -> str:
    """A Fig. 8 panel's title in two lines, "lqg-ekf: Fig. 8 (a)" over "LQG dynamic regulator
    with EKF", each wrapped to a panel's width; a description without a "LABEL: " goes under
    the scenario id."""
    label, _, rest = description.partition(": ")
    lines = [f"{scenario}: {label}", rest] if rest else [scenario, description]
    return "\n".join(textwrap.fill(line, PANEL_TITLE_CHARACTERS) for line in lines)


def figure_8(recorders: dict, titles: dict):
    """2×2 end-effector paths, as the paper's Fig. 8 (a)–(d), laid out as saved; missing runs
    stay empty.

    Parameters
    ----------
    recorders : dict
        A :class:`~.observers.MemoryRecorder` of each scenario run, by scenario id.
    titles : dict
        The description of each scenario, by scenario id.

    Returns
    -------
    matplotlib.figure.Figure
        The figure (a pyplot figure: the caller closes it).
    """
    figure, grid = plt.subplots(2, 2, figsize=(9, 9))
    for scenario, axes in zip(FIGURE_8_LAYOUT, grid.ravel()):
        if scenario in recorders:
            _draw_path(axes, recorders[scenario], _panel_title(scenario, titles[scenario]))
        else:
            axes.set_title(f"{scenario}: not run", fontsize=9)
            axes.axis("off")
    return _laid_out(figure)


def plot_figure_8(recorders: dict, titles: dict, path: Path) -> Path:
    """Write :func:`figure_8` to a PNG file.

    Parameters
    ----------
    recorders, titles : dict
        As :func:`figure_8` takes them.
    path : pathlib.Path
        The PNG file to write.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    return _write(figure_8(recorders, titles), path)
