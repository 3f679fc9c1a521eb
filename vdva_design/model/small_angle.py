r"""cos τ, sin τ and the SOGI's exact map as truncated power series, with proved bounds: no libm in the step.

A moving absorber rotates its state by τ = Ω_kT each step
(:mod:`vdva_design.model.adaptive_absorbers`) and an estimated one also advances its SOGI by
the exact map at τ = ω'T (:func:`~vdva_design.model.frequency_estimator.sogi_advance`).
Both need functions of τ only on the absorber's declared range, 0 < τ ≤ τ_max = ω_max·T
(≤ π/2 by the validation's half-Nyquist limit, and about 0.03 on the paper's vehicle at
1 kHz). There a Taylor polynomial of a few terms is exact to below half an ulp, so the step
evaluates polynomials (Horner: multiplications and additions) instead of calling cos, sin
and expm1. The number of terms is chosen at generation, for the declared τ_max and the
precision (:class:`AngleSpan`), as the fewest whose proved truncation bound is at most
:data:`TRUNCATION` of that precision.

**The rotation** (:func:`cos_sin`). With m + 1 terms each,
C(τ) = Σ_{j≤m} (−1)^j τ^{2j}/(2j)! and S(τ) = Σ_{j≤m} (−1)^j τ^{2j+1}/(2j+1)!; by Lagrange's
remainder |C − cos τ| ≤ τ^{2m+2}/(2m+2)! and |S − sin τ| ≤ τ^{2m+3}/(2m+3)!.

**The SOGI map** (:func:`sogi_series`). With M = [[−k, −1], [1, 0]] (characteristic
polynomial λ² + kλ + 1, 0 < k < 2), Cayley–Hamilton gives M^n = p_n I + q_n M with
p_{n+1} = −q_n, q_{n+1} = p_n − k q_n (p_0 = 1, q_0 = 0), so
e^{Mτ} = Φ₂₂(τ) I + S(τ) M with S = Σ q_n τ^n/n! (= e^{−kτ/2} sin(bτ)/b) and
h = 1 − Φ₂₂ = −Σ_{n≥2} p_n τ^n/n!. The map needs S₁ = S/τ and H₁ = h/τ (its φ₁(Mτ)(0, 1) is
(−H₁, S₁ + kH₁)); both are series without cancellation (h ≈ τ²/2 is computed as such, the
float-robust grouping of the map). **Bound**: q_n = U_{n−1}(−k/2) (Chebyshev's second kind:
q_{n+1} = −k q_n − q_{n−1}), so |q_n| ≤ n and |p_n| = |q_{n−1}| ≤ n − 1 for every k in (0, 2).
Truncated after n = N, both remainders are at most
Σ_{n>N} n τ^{n−1}/n! = Σ_{j≥N} τ^j/j! ≤ B_N(τ) = τ^N/N! · (N+1)/(N+1−τ), for any k.
Hence every entry of Φ is within (1+k)τB_N of the exact one and each of φ₁'s within (1+k)B_N:
the map's next state is within (1+k)B_N (τ(|y₀| + |y₁|) + k|Δv|) of the exact map's, on the
state y = x − (0, kv) and the input's change Δv (:func:`sogi_map_bound`).

Examples
--------
>>> span = AngleSpan(tau_max=0.03)
>>> span.rotation_terms(), span.sogi_terms()
(4, 8)
>>> c, s = cos_sin(0.03, span)
>>> abs(c - math.cos(0.03)) < 1e-17 and abs(s - math.sin(0.03)) < 1e-17
True
>>> AngleSpan(tau_max=0.03, precision="float").rotation_terms()
3
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["ANY_RANGE", "TRUNCATION", "UNIVERSAL_TAU_MAX", "AngleSpan", "cos_sin", "horner", "rotation_bound",
           "sogi_bound", "sogi_map_bound", "sogi_series"]

#: The truncation bound the series are chosen for, per precision: half an ulp of 1 in double
#: (2⁻⁵⁴), in float (2⁻²⁵): below the rounding of the step's own arithmetic.
TRUNCATION = {"double": 2.0 ** -54, "float": 2.0 ** -25}
#: The largest τ = ω_max·T any moving absorber may have: the validation's half-Nyquist limit,
#: ω_max ≤ π/(2T) (the bound of a step built without a declared range).
UNIVERSAL_TAU_MAX = 0.5 * math.pi


def rotation_bound(tau: float, terms: int) -> float:
    """The proved bound on |C − cos τ| and |S − sin τ| with ``terms`` terms each (τ ≥ 0, rad)."""
    return max(tau ** (2 * terms) / math.factorial(2 * terms),
               tau ** (2 * terms + 1) / math.factorial(2 * terms + 1))


def sogi_bound(tau: float, terms: int) -> float:
    """B_N(τ) of the module notes: the bound on |S₁ − S/τ| and |H₁ − h/τ| for N = ``terms``
    (0 ≤ τ < N + 1, rad), for every SOGI damping 0 < k < 2."""
    n = terms
    return tau ** n / math.factorial(n) * (n + 1) / (n + 1 - tau)


def sogi_map_bound(k: float, tau: float, terms: int, y, dv: float) -> float:
    """The bound of the module notes on |x⁺ − x⁺_exact| (each entry, unit of the state) of the
    series map at τ (rad) on y = x − (0, k v) (two entries) and Δv = v − last."""
    return (1.0 + k) * sogi_bound(tau, terms) * (tau * (abs(y[0]) + abs(y[1])) + k * abs(dv))


@dataclass(frozen=True)
class AngleSpan:
    """The range of τ = Ω_kT a series is built for, and its precision.

    Attributes
    ----------
    tau_max : float
        The largest τ, rad (ω_max·T of the declared range; at most π/2).
    precision : str
        ``"double"`` or ``"float"``: the step's real type, whose :data:`TRUNCATION` the terms
        are chosen for.
    """

    tau_max: float = UNIVERSAL_TAU_MAX
    precision: str = "double"

    def _fewest(self, bound) -> int:
        eps = TRUNCATION[self.precision]
        return next(n for n in range(1, 64) if bound(self.tau_max, n) <= eps)

    def rotation_terms(self) -> int:
        """Terms of each of C and S (:func:`rotation_bound` ≤ :data:`TRUNCATION`)."""
        return self._fewest(rotation_bound)

    def sogi_terms(self) -> int:
        """N of the SOGI's series (:func:`sogi_bound` ≤ :data:`TRUNCATION`)."""
        return self._fewest(sogi_bound)


#: The span of a step built without a declared range: any valid one (τ ≤ π/2), double.
ANY_RANGE = AngleSpan()


def horner(coefficients, x):
    """Σ c_j x^j by Horner's rule (CasADi or float; ``coefficients`` lowest first)."""
    out = coefficients[-1]
    for c in reversed(coefficients[:-1]):
        out = c + x * out
    return out


def cos_sin(tau, span: AngleSpan):
    """(C(τ), S(τ)): cos τ and sin τ by their Taylor polynomials (module notes), CasADi or float."""
    m = span.rotation_terms()
    t2 = tau * tau
    c = [(-1.0) ** j / math.factorial(2 * j) for j in range(m)]
    s = [(-1.0) ** j / math.factorial(2 * j + 1) for j in range(m)]
    return horner(c, t2), tau * horner(s, t2)


def sogi_series(k, tau, span: AngleSpan):
    """(S₁, H₁) = (S/τ, h/τ) of the SOGI of damping ``k`` at τ (module notes), CasADi or float;
    their coefficients are polynomials in ``k`` (numbers when ``k`` is)."""
    n = span.sogi_terms()
    p, q = [1.0], [0.0]
    for _ in range(n):
        p, q = [*p, -q[-1]], [*q, p[-1] - k * q[-1]]
    s1 = [q[j + 1] / math.factorial(j + 1) for j in range(n)]
    g = [-p[j + 2] / math.factorial(j + 2) for j in range(n - 1)]     # h/τ² = Σ g_j τ^j
    return horner(s1, tau), tau * horner(g, tau)
