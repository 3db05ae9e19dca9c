"""Every scenario of the paper through the four FMUs, short and (marked slow) in full."""

import json

from matplotlib import pyplot as plt
import numpy as np
import pytest

from flexible_robot_cosim.orchestrator.cli import main
from flexible_robot_cosim.orchestrator.reporting.metrics import REFERENCE, TIP, tracking_error
from flexible_robot_cosim.orchestrator.reporting.observers import MemoryRecorder
from flexible_robot_cosim.orchestrator.reporting.plots import FIGURE_8_LAYOUT, figure_8
from flexible_robot_cosim.orchestrator.master.scenario import run_scenario
from flexible_robot_cosim.orchestrator.ssp_io.package import list_scenarios

from tests.long_forms import SCENARIO_STOP_TIME, long_form

from .test_ssp import SCENARIOS

METRIC_KEYS = {"rms_tracking_error", "max_tracking_error", "final_tracking_error",
               "rms_deflection", "max_deflection", "residual_deflection", "rms_torque",
               "max_torque", "rms_theta_estimation_error", "rms_omega_estimation_error",
               "wall_time", "real_time_factor", "status"}
PLOTS = {"path.png", "tracking_error.png", "deflections.png", "torques.png", "adaptation.png"}


@pytest.mark.parametrize("scenario", sorted(SCENARIOS))
def test_every_scenario_runs_for_one_second(ssp_package, tmp_path, scenario):
    result = run_scenario(ssp_package, scenario, tmp_path, stop_time=1.0, csv_every=1,
                          progress=False)
    assert result.error is None and result.metrics["status"] == "completed"
    folder = tmp_path / scenario
    assert PLOTS | {"results.csv", "metrics.json"} <= {p.name for p in folder.iterdir()}
    metrics = json.loads((folder / "metrics.json").read_text())
    assert METRIC_KEYS <= set(metrics) and metrics["simulated_time"] == 1.0
    table = np.genfromtxt(folder / "results.csv", delimiter=",", names=True)
    assert len(table) == 1001 and table["time"][-1] == 1.0
    # The metric is the true flexible tip against the reference, recomputed from the CSV.
    error = np.hypot(table["plantx_tip"] - table["trajectoryx_ref"],
                     table["planty_tip"] - table["trajectoryy_ref"])
    assert metrics["rms_tracking_error"] == pytest.approx(np.sqrt(np.mean(error**2)), rel=1e-12)
    assert np.all(np.isfinite(tracking_error(result.recorder)))
    # λ where the FLS acts, α where the FLAEKF runs (the scenario's parameters, MODEL.md §5).
    for column, prefix, acts in (("controllerlambda", "lambda", scenario.startswith("fls-")),
                                 ("estimatoralpha", "alpha", scenario.endswith("-flaekf"))):
        if acts:
            assert (metrics[f"{prefix}_mean"], metrics[f"{prefix}_max"]) == pytest.approx(
                (np.mean(table[column]), np.max(table[column])), rel=1e-12)
        else:
            assert metrics[f"{prefix}_mean"] is None


def test_gauss_seidel_and_jacobi_differ_by_the_feedthrough_delay_only(ssp_package, tmp_path):
    runs = {a: run_scenario(ssp_package, "lqg-ekf", tmp_path / a, stop_time=0.5, algorithm=a,
                            progress=False) for a in ("gauss-seidel", "jacobi")}
    gs, jacobi = (runs[a].metrics["rms_tracking_error"] for a in ("gauss-seidel", "jacobi"))
    assert gs != jacobi and abs(gs - jacobi) < 0.5 * gs


def test_a_diverging_run_reports_where_and_keeps_its_results(ssp_package, tmp_path, capsys):
    code = main(["run", "baseline", "--stop-time", "2", "--ssp", str(ssp_package), "--out",
                 str(tmp_path), "--csv-every", "1", "--set", "plant.Ja1=0", "--set", "plant.Ja2=0"])
    assert code == 1
    assert "plant: fmi2DoStep at t = " in capsys.readouterr().err
    metrics = json.loads((tmp_path / "baseline" / "metrics.json").read_text())
    assert metrics["status"] == "diverged" and 0.0 < metrics["status_time"] < 2.0
    rows = (tmp_path / "baseline" / "results.csv").read_text().splitlines()
    assert len(rows) == 2 + round(metrics["status_time"] / 1e-3)


def test_a_bad_override_names_the_fmu_and_the_variable(ssp_package, tmp_path, capsys):
    code = main(["run", "baseline", "--stop-time", "0.01", "--ssp", str(ssp_package), "--out",
                 str(tmp_path), "--set", "controller.Kss=1"])
    assert code == 2
    assert "controller: no parameter named 'Kss'; did you mean Ks" in capsys.readouterr().err


def test_a_refused_parameter_is_bad_input_with_the_fmus_message(ssp_package, tmp_path, capsys):
    code = main(["run", "baseline", "--stop-time", "0.01", "--ssp", str(ssp_package), "--out",
                 str(tmp_path), "--set", "plant.L1=-4.5"])
    assert code == 2
    error = capsys.readouterr().err
    assert "plant: parameters refused at initialisation, before any step" in error
    assert "invalid parameter L1 = -4.5 must be finite and > 0" in error
    assert not (tmp_path / "baseline" / "metrics.json").exists()


def test_list_names_every_scenario(ssp_package, capsys):
    assert main(["list", "--ssp", str(ssp_package)]) == 0
    printed = capsys.readouterr().out
    assert all(s in printed for s in SCENARIOS) and "Fig. 8 (c)" in printed


def _square_path(points=400):
    """A recorder of a tip that follows a 1 m square reference closely (a full run's path)."""
    corners = np.array([[0.5, -1.5], [1.5, -1.5], [1.5, -2.5], [0.5, -2.5], [0.5, -1.5]])
    along = np.linspace(0.0, 4.0, points)
    reference = np.column_stack([np.interp(along, range(5), corners[:, i]) for i in (0, 1)])
    recorder = MemoryRecorder()
    recorder.started([*REFERENCE, *TIP], points - 1)
    for k, point in enumerate(reference):
        recorder.step_complete(k, k * 0.1, [point, point + 0.02 * np.sin(k / 10)])
    return recorder


def test_figure_8_keeps_every_panel_title_inside_the_figure(ssp_package):
    descriptions = {s.id: s.description for s in list_scenarios(ssp_package)}
    figure = figure_8({scenario: _square_path() for scenario in FIGURE_8_LAYOUT}, descriptions)
    try:
        figure.canvas.draw()
        renderer = figure.canvas.get_renderer()
        inside = figure.bbox
        for axes in figure.axes:
            title = axes.title.get_window_extent(renderer)
            assert (title.x0 >= inside.x0 and title.x1 <= inside.x1 and title.y0 >= inside.y0
                    and title.y1 <= inside.y1), f"{axes.get_title()!r} at {title} in {inside}"
    finally:
        plt.close(figure)


@long_form
@pytest.mark.slow
def test_all_scenarios_and_fls_tracks_better_than_baseline(full_runs):
    """``cosim run all`` (the run's ``full_runs``, which exits 0): 3 s of each scenario, the
    full 42 s in the long form."""
    metrics = {s: json.loads((full_runs / s / "metrics.json").read_text()) for s in SCENARIOS}
    assert all(m["status"] == "completed" and m["simulated_time"] == SCENARIO_STOP_TIME
               for m in metrics.values())
    baseline = metrics["baseline"]["rms_tracking_error"]
    for fls in ("fls-lqg-ekf", "fls-lqg-flaekf"):
        assert metrics[fls]["rms_tracking_error"] < baseline
    summary = (full_runs / "summary.md").read_text()
    assert all(s in summary for s in SCENARIOS) and "holds" in summary
    assert (full_runs / "figure_8.png").stat().st_size > 10_000
