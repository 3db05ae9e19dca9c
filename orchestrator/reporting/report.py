"""``summary.md`` of ``cosim run all``: every scenario's metrics and the paper's claims checked.

The tracking claims are MODEL.md §5's, each tested on the RMS tracking error; the vibration
claims (:mod:`.claims`) on the tip deflections.  Each has its criterion written next to it
and is marked *holds* or *does not hold* with the numbers behind it.  Then how the FLS and
the FLAEKF acted in each scenario (:mod:`.adaptation_report`).
"""

from __future__ import annotations

from pathlib import Path

from . import plot_process
from .adaptation_report import adaptation_lines, adaptation_summary
from .claims import VIBRATION_CLAIMS, criterion_of_one_run
from .metrics import DEFLECTION_DEFINITIONS

TABLE_KEYS = [("rms_tracking_error", "RMS e [m]", "{:.4f}"), ("max_tracking_error", "max e [m]", "{:.4f}"),
              ("final_tracking_error", "final e [m]", "{:.4f}"),
              ("rms_deflection", "RMS δ [m]", "{:.2e}"), ("residual_deflection", "residual δ [m]", "{:.2e}"),
              ("hold_deflection", "hold δ [m]", "{:.2e}"),
              ("rms_torque", "RMS τ [N·m]", "{:.1f}"), ("max_torque", "max τ [N·m]", "{:.1f}"),
              ("rms_theta_estimation_error", "θ est. RMS [rad]", "{:.2e}"),
              ("rms_omega_estimation_error", "θ̇ est. RMS [rad/s]", "{:.2e}"),
              ("wall_time", "wall [s]", "{:.1f}"), ("real_time_factor", "RTF", "{:.1f}")]

#: "A lot" and "≈" of the claims, made explicit.
FLS_IMPROVEMENT = 0.25
FILTER_INDIFFERENCE = 0.10


def _claims(rms: dict) -> list[tuple[str, str, bool | None, str]]:
    """(claim, criterion, holds (None: scenarios missing), numbers)."""

    def have(*ids):
        return all(i in rms for i in ids)

    found = []
    if have("baseline", "lqg-ekf", "lqg-flaekf"):
        found.append(("Filtering alone improves tracking a little",
                      "RMS e of lqg-ekf and lqg-flaekf below baseline's",
                      rms["lqg-ekf"] < rms["baseline"] and rms["lqg-flaekf"] < rms["baseline"],
                      f"baseline {rms['baseline']:.4f}, lqg-ekf {rms['lqg-ekf']:.4f}, "
                      f"lqg-flaekf {rms['lqg-flaekf']:.4f} m"))
        found.append(("The FLAEKF is slightly better than the EKF", "RMS e lqg-flaekf < lqg-ekf",
                      rms["lqg-flaekf"] < rms["lqg-ekf"],
                      f"lqg-flaekf {rms['lqg-flaekf']:.4f} vs lqg-ekf {rms['lqg-ekf']:.4f} m"))
    if have("lqg-ekf", "lqg-flaekf", "fls-lqg-ekf", "fls-lqg-flaekf"):
        gains = [1 - rms["fls-lqg-ekf"] / rms["lqg-ekf"], 1 - rms["fls-lqg-flaekf"] / rms["lqg-flaekf"]]
        found.append(("FLS vibration suppression improves tracking a lot",
                      f"FLS lowers RMS e by at least {FLS_IMPROVEMENT:.0%} with either filter",
                      min(gains) >= FLS_IMPROVEMENT,
                      f"reduction {gains[0]:.1%} (EKF), {gains[1]:.1%} (FLAEKF)"))
        spread = abs(rms["fls-lqg-ekf"] - rms["fls-lqg-flaekf"]) / max(rms["fls-lqg-ekf"],
                                                                       rms["fls-lqg-flaekf"])
        found.append(("With FLS the choice of filter hardly matters (FLS+EKF ≈ FLS+FLAEKF)",
                      f"RMS e differ by less than {FILTER_INDIFFERENCE:.0%}",
                      spread < FILTER_INDIFFERENCE,
                      f"fls-lqg-ekf {rms['fls-lqg-ekf']:.4f}, fls-lqg-flaekf "
                      f"{rms['fls-lqg-flaekf']:.4f} m ({spread:.1%} apart)"))
    if have("pid", "fls-lqg-ekf", "fls-lqg-flaekf"):
        found.append(("FLS beats classical PID", "RMS e of both FLS scenarios below pid's",
                      max(rms["fls-lqg-ekf"], rms["fls-lqg-flaekf"]) < rms["pid"],
                      f"pid {rms['pid']:.4f}, fls-lqg-ekf {rms['fls-lqg-ekf']:.4f}, "
                      f"fls-lqg-flaekf {rms['fls-lqg-flaekf']:.4f} m"))
    return found


def _vibration_claims(metrics: dict) -> list[tuple[str, str, bool, str]]:
    """(claim, criterion, holds, numbers) of the vibration claims whose scenarios completed
    and gave the claim's metric."""
    found = []
    for claim, metric, pairs in VIBRATION_CLAIMS:
        if not all(metrics.get(s, {}).get(metric) is not None for pair in pairs for s in pair):
            continue
        value = lambda scenario: metrics[scenario][metric]
        numbers = "; ".join(f"{a} {1e3 * value(a):.2f} vs {b} {1e3 * value(b):.2f} mm "
                            f"({value(a) / value(b) - 1:+.1%})" for a, b in pairs)
        found.append((claim, criterion_of_one_run(metric, pairs),
                      all(value(a) < value(b) for a, b in pairs), numbers))
    return found


SUMMARY_FILES = ("summary.md", "figure_8.png")


def write_summary(results: list, out: Path) -> Path:
    """Write ``out/summary.md`` and ``out/figure_8.png`` from the runs' results."""
    lines = ["# Flexible-robot co-simulation: the paper's scenarios", "",
             "| scenario | status | " + " | ".join(label for _, label, _ in TABLE_KEYS) + " |",
             "|---|---|" + "---|" * len(TABLE_KEYS)]
    for result in results:
        m = result.metrics
        cells = [fmt.format(m[key]) if isinstance(m.get(key), float) else "–" for key, _, fmt in TABLE_KEYS]
        status = m["status"] + (f" at {m['status_time']:.3f} s" if "status_time" in m else "")
        lines.append(f"| {result.scenario} | {status} | " + " | ".join(cells) + " |")
    finished = {r.scenario: r.metrics for r in results if r.metrics["status"] == "completed"}
    completed = {scenario: metrics["rms_tracking_error"] for scenario, metrics in finished.items()}
    for title, found in (("claims (MODEL.md §5), on the RMS tracking error of the true tip",
                          _claims(completed)),
                         ("vibration claims, on the tip deflections", _vibration_claims(finished))):
        lines += ["", f"## The paper's {title}", "",
                  "| claim | criterion | verdict | numbers |", "|---|---|---|---|"]
        lines += [f"| {claim} | {test} | {'holds' if holds else 'does not hold'} | {numbers} |"
                  for claim, test, holds, numbers in found]
    lines += ["", "Claims whose scenarios did not all complete, or whose metric a run could "
              "not give (a run shorter than a side has no residual deflection), are left out. "
              + DEFLECTION_DEFINITIONS, ""]
    lines += adaptation_lines(adaptation_summary([r.metrics for r in results],
                                                 lambda metrics: ""), None)
    lines += ["The paper reports Matlab/Simulink execution times of 9 min 44 s (no filtering or "
              "suppression), 14 min 37 s (FLS + EKF) and 14 min 6 s (FLS + FLAEKF).", "",
              "![Fig. 8 layout](figure_8.png)", ""]
    recorders = {r.scenario: r.recorder for r in results if r.recorder is not None
                 and len(r.recorder.table) > 1}
    plot_process.draw([("plot_figure_8", (recorders, {r.scenario: r.description for r in results},
                                          out / "figure_8.png"))])
    path = out / "summary.md"
    path.write_text("\n".join(lines), encoding="utf-8")
    return path
