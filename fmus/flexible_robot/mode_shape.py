"""Clamped-free assumed mode of an Euler-Bernoulli link (MODEL.md §1, paper eq. 8)."""

from dataclasses import dataclass
from functools import cached_property
import math

import numpy as np

#: First root of cos(b) cosh(b) + 1 = 0 (the paper's (i - 0.5)π is only its approximation).
BETA_1 = 1.875104068711961

#: Gauss-Legendre nodes for the modal integrals; the integrands are entire functions of x
#: of modest growth on [0, L], so 32 nodes give them to machine precision.
_QUADRATURE_NODES = 32


@dataclass(frozen=True)
class ModeShape:
    """First cantilever mode φ(x) = A [cosh λx − cos λx − k (sinh λx − sin λx)].

    Parameters
    ----------
    length : float
        Link length L [m].
    amplitude : float
        Amplitude constant A of eq. (8); the tip value is φ(L) = 2A.
    beta : float
        Root β = λL of the characteristic equation.
    """

    length: float
    amplitude: float = 0.1
    beta: float = BETA_1

    @cached_property
    def wavenumber(self) -> float:
        """λ = β / L [1/m]."""
        return self.beta / self.length

    @cached_property
    def k(self) -> float:
        """k = (cos β + cosh β) / (sin β + sinh β)."""
        b = self.beta
        return (math.cos(b) + math.cosh(b)) / (math.sin(b) + math.sinh(b))

    def value(self, x):
        """φ(x) [-] (times the modal amplitude q it is a deflection in m)."""
        z = self.wavenumber * np.asarray(x, dtype=float)
        return self.amplitude * (np.cosh(z) - np.cos(z) - self.k * (np.sinh(z) - np.sin(z)))

    def slope(self, x):
        """φ′(x) [1/m]."""
        lam = self.wavenumber
        z = lam * np.asarray(x, dtype=float)
        return self.amplitude * lam * (np.sinh(z) + np.sin(z) - self.k * (np.cosh(z) - np.cos(z)))

    def curvature(self, x):
        """φ″(x) [1/m²]."""
        lam = self.wavenumber
        z = lam * np.asarray(x, dtype=float)
        return self.amplitude * lam**2 * (np.cosh(z) + np.cos(z) - self.k * (np.sinh(z) + np.sin(z)))

    def integral(self, integrand) -> float:
        """∫₀ᴸ integrand(x) dx by Gauss-Legendre quadrature.

        Parameters
        ----------
        integrand : callable
            Vectorised function of x [m].
        """
        nodes, weights = np.polynomial.legendre.leggauss(_QUADRATURE_NODES)
        half = 0.5 * self.length
        x = half * (nodes + 1.0)
        return float(half * np.dot(weights, integrand(x)))
