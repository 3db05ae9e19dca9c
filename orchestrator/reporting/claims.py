"""The paper's vibration claims, as data: which runs are compared on which metric.

"The FLS adaptive strategy is more effective in suppressing nonlinear elastic vibrations than
noise filtering algorithms" (Conclusions); "a fuzzy logic system (FLS) is included to adapt
the control law and suppress residual vibrations" (Introduction).  Each claim is that every
pair's ``a − b`` of its metric is below zero: ``cosim run all`` (:mod:`.report`) judges it on
one run of each scenario, ``cosim sweep`` and ``cosim study`` (:mod:`..sweeps.sweep_report`)
on the paired 95 % intervals.
"""

from __future__ import annotations

#: The FLS added to each filter: FLS with EKF against LQG with EKF, and with the FLAEKF.
FLS_ADDED = (("fls-lqg-ekf", "lqg-ekf"), ("fls-lqg-flaekf", "lqg-flaekf"))
#: Every FLS scenario against every filtering-only one (the paper's Fig. 8 c, d against a, b):
#: the FLS with either filter below either filter alone.  Stronger than :data:`FLS_ADDED`,
#: whose pairs it holds after the two across the filters: fls-lqg-ekf − lqg-flaekf is the
#: FLS's effect on LQG with EKF against the adaptive filter's (both from lqg-ekf).
FLS_AGAINST_FILTERING = (("fls-lqg-ekf", "lqg-flaekf"), ("fls-lqg-flaekf", "lqg-ekf"),
                         *FLS_ADDED)

#: The metrics the vibration claims are judged on, and how the criteria name them.
DEFLECTION_METRICS = {"rms_deflection": "RMS tip deflection",
                      "residual_deflection": "residual deflection"}

#: (claim, metric, pairs (a, b), each claimed a − b < 0).
VIBRATION_CLAIMS = (
    ("FLS lowers the RMS tip deflection", "rms_deflection", FLS_ADDED),
    ("FLS lowers the residual deflection", "residual_deflection", FLS_ADDED),
    ("FLS suppresses vibration more than filtering does", "rms_deflection",
     FLS_AGAINST_FILTERING),
)


def criterion(metric: str, pairs) -> str:
    """The criterion of a vibration claim on paired differences: ``a − b < 0 and … (metric)``."""
    return " and ".join(f"{a} − {b} < 0" for a, b in pairs) + f" ({DEFLECTION_METRICS[metric]})"


def criterion_of_one_run(metric: str, pairs) -> str:
    """The criterion of a vibration claim on one run of each scenario, in words."""
    return f"{DEFLECTION_METRICS[metric]} of " + ", ".join(
        f"{a} below {b}'s" for a, b in pairs)
