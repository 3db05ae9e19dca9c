"""The FlexibleRobot plant of MODEL.md §1, stepped as the FMU is: RK4 with the torque and
the disturbance held over each communication step, fresh measurement noise at each point.

Noise, as the FMU's README specifies it: two child generators of
``numpy.random.SeedSequence(seed)``, the first drawing the standard normal pair of each
step's disturbance (scaled by σw·√(1 ms/h)), the second six standard normals at each
communication point (θ₁, θ₂, θ̇₁, θ̇₂ and the two deflections).
"""

from __future__ import annotations

import math

import numpy as np

from .arm import Arm, ArmModel

START = (-0.927295218, 0.283794109)


def plant_outputs(times, torques, seed=1, sigma_w=0.5, sigma_theta=2e-3, sigma_omega=2e-2,
                  sigma_delta=0.0, arm=Arm()):
    """Output rows at ``times`` with ``torques[k]`` held over [tₖ, tₖ₊₁] (1 ms at most)."""
    model = ArmModel(arm)
    process, measurement = (np.random.default_rng(s)
                            for s in np.random.SeedSequence(seed).spawn(2))
    w = process.standard_normal((len(times), 2))
    v = measurement.standard_normal((len(times), 6))
    x = np.array([*START, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    rows = []
    for k in range(len(times)):
        th1, th2, q1, q2, dth1, dth2, dq1, dq2 = x
        d1, d2 = model.deflections(x[:4])
        rows.append([th1, th2, dth1, dth2, q1, q2, dq1, dq2,
                     d1 + sigma_delta * v[k, 4], d2 + sigma_delta * v[k, 5], *model.tip(x[:4]),
                     th1 + sigma_theta * v[k, 0], th2 + sigma_theta * v[k, 1],
                     dth1 + sigma_omega * v[k, 2], dth2 + sigma_omega * v[k, 3],
                     model.energy(x)])
        if k + 1 < len(times):
            h = times[k + 1] - times[k]
            scale = sigma_w * math.sqrt(1e-3 / h)
            tau = (torques[k][0] + scale * w[k, 0], torques[k][1] + scale * w[k, 1])
            steps = max(1, math.ceil(h / 1e-3 - 1e-9))
            for _ in range(steps):
                x = model.rk4(x, tau, h / steps)
    return np.array(rows)
