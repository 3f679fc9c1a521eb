"""The exact zero-order-hold update of the virtual absorbers (Eq. 14's ODE).

One map, used by the discrete controller and by the sampled-loop analyses.
"""

from __future__ import annotations

import numpy as np
import sympy as sp

__all__ = [
    "absorber_zoh_map",
    "absorber_zoh_matrix",
    "absorber_zoh_update",
]


# --------------------------------------------------------------------------- discretisation

def absorber_zoh_update(eta, deta, e, omega, period):
    """Exact zero-order-hold step of one absorber, η̈ = −Ω²(η − e) with e held.

    Keeps the discrete poles at e^{±jΩT} (forward Euler would push them outside
    the unit circle and move the notch).

    Parameters
    ----------
    eta, deta : expression or float
        η_k and η̇_k at the start of the step.
    e : expression or float
        The tracking error held over the step.
    omega : expression or float
        Ω, rad/s.
    period : expression or float
        T, s.

    Returns
    -------
    (eta_next, deta_next)

    Examples
    --------
    >>> import math
    >>> h, dh = absorber_zoh_update(1.0, 0.0, 0.0, 2.0, math.pi / 4)   # a quarter period
    >>> round(h, 12), round(dh, 12)
    (0.0, -2.0)
    """
    c, s = sp.cos(omega * period), sp.sin(omega * period)
    if all(isinstance(z, int | float) for z in (eta, deta, e, omega, period)):
        c, s = float(c), float(s)
    return absorber_zoh_map(eta, deta, e, omega, c, s)


def absorber_zoh_matrix(omega: float, period: float) -> np.ndarray:
    """The 2 × 3 matrix of :func:`absorber_zoh_update`: (η, η̇)_next = Φ·(η, η̇, e).

    The update is linear in (η, η̇, e); its columns are read off unit inputs, so the
    sampled-loop analyses use the very map the model defines.

    >>> absorber_zoh_matrix(2.0, 0.0).tolist()              # T = 0: the identity on (η, η̇)
    [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
    """
    cols = [absorber_zoh_update(*unit, float(omega), period)
            for unit in ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))]
    return np.array([[float(h) for h, _ in cols], [float(dh) for _, dh in cols]])


def absorber_zoh_map(eta, deta, e, omega, cos_wt, sin_wt):
    """:func:`absorber_zoh_update` given cos ΩT and sin ΩT, on any arithmetic (SymPy, CasADi).

    The discrete controller step passes cos ΩT and sin ΩT as parameters, so its
    generated C never evaluates a trigonometric function for the absorbers.

    Examples
    --------
    >>> import math
    >>> absorber_zoh_map(1.0, 0.0, 0.0, 2.0, math.cos(math.pi / 2), 1.0)[1]
    -2.0
    """
    d = eta - e
    # sin ΩT / Ω grouped: one number when the parameters are compiled in
    return e + d * cos_wt + deta * (sin_wt / omega), -d * omega * sin_wt + deta * cos_wt
