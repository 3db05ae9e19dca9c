"""MODEL.md §2: the 12.6 m square, corners from (6.3, −6.3) counter-clockwise, each side in
10 s with s(τ) = 10τ³ − 15τ⁴ + 6τ⁵, then holding the start corner."""

import numpy as np


def square_outputs(times, side=12.6, cx=0.0, cy=0.0, period=10.0):
    """(x, y, vx, vy, ax, ay) rows at ``times``."""
    h = side / 2
    corners = np.array([[cx + h, cy - h], [cx + h, cy + h], [cx - h, cy + h], [cx - h, cy - h],
                        [cx + h, cy - h]])
    rows = []
    for t in np.asarray(times, dtype=float):
        leg = int(t // period)
        if t <= 0.0 or leg >= 4:
            rows.append([*corners[0], 0.0, 0.0, 0.0, 0.0])
            continue
        tau = t / period - leg
        s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
        ds = (30 * tau**2 - 60 * tau**3 + 30 * tau**4) / period
        dds = (60 * tau - 180 * tau**2 + 120 * tau**3) / period**2
        d = corners[leg + 1] - corners[leg]
        rows.append([*(corners[leg] + s * d), *(ds * d), *(dds * d)])
    return np.array(rows)
