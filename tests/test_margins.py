"""Loop margins for any number of absorbers, against python-control and a dense grid.

References, both built from the design's gains independently of
:mod:`vdva_design.analysis.margins`:

* python-control: ``control.stability_margins`` of L(s) = C(s)/(M s²) formed by
  transfer-function arithmetic, C = β0 + β1 s + Σ k_k s²/(s² + Ω_k²). Where it is
  unreliable (0.10.2), and what is done instead:

  - it takes the sign changes of Im L at the absorber poles ±jΩ_k (|L| = ∞, the
    phase jumps by 180°) and at ω = 0 for phase crossovers, with gain margin ≈ 0;
    those are dropped (within 1e-6 relative of Ω_k, and ω = 0). For these loops
    Im L(jω) = −β1/(Mω) exactly, so no genuine phase crossover exists for β1 ≠ 0:
    after the filter none is left, and vdva's gain margins are ``inf`` and 0;
  - its stability margin lists only the stationary points of |1 + L(jω)| at finite
    ω and misses the infimum 1 approached as ω → ∞ (L strictly proper), so it can
    report values > 1; the reference is min(its values, 1);
  - ``stability_margins`` without ``returnall`` also reports the gain margin of a
    spurious crossing at Ω_k; only ``returnall=True`` lists are used here.

* a dense grid: 2·10⁵ logarithmic points over 10 decades plus points clustered
  within 10⁻¹²…10⁻¹ (relative) of each Ω_k and each closed-loop pole magnitude
  (poles of ``control.feedback``), L evaluated in its partial-fraction form; crossings
  interpolated linearly between the grid points that bracket them.

Unstable loops: with every gain positive the loop is passive (the energy of Eqs. 10–11
summed over all absorbers is a Lyapunov function with V̇ = −β1 ė²) and always Hurwitz,
so the unstable draws use negative damping β1 < 0 or a negative β0, magnitudes still
log-uniform.
"""

from __future__ import annotations

import math
from dataclasses import replace

import control as ct
import numpy as np
import pytest

from vdva_design.analysis.baseline_compare import VdvaAxis
from vdva_design.analysis.checks import check_design
from vdva_design.analysis.linear_loop import axis_statespace, characteristic_coefficients, loop_matrices
from vdva_design.analysis.margins import LoopPolynomials, loop_margins, loop_polynomials, polynomial_margins
from vdva_design.analysis.vehicle_loop import lagged_margins, vehicle_loop
from vdva_design.design import AXES, Absorber, paper_design
from vdva_design.tuning.tune import tune

PAPER = paper_design()

#: Gains of the issue-9 regression case: the paper vehicle with three absorbers on φ
#: (100, 130, 160 rad/s) and θ (80, 110, 140 rad/s), tuned by
#: ``vdva_design.tuning.tune.tune(design, "optimal")`` (default bounds, seed 0) at commit
#: 4d3b2cb (37 s, so hard-coded; :func:`test_regression_case_tuned_afresh` re-tunes).
#: axis → (β0, β1, ((Ω_k, m_a,k), …)).
REGRESSION_GAINS = {
    "phi": (193.22388092002768, 2.604863044182342,
            ((100.0, 0.006319221213317292), (130.0, 0.0023938636014325778),
             (160.0, 0.003123530686096481))),
    "theta": (131.82240697376204, 2.5707357793275047,
              ((80.0, 0.009650488909328174), (110.0, 0.00327558599593289),
               (140.0, 0.0040671811937412344))),
}


def _with_axis(design, axis, beta0, beta1, absorbers):
    loop = replace(design.axes[axis], beta0=float(beta0), beta1=float(beta1),
                   absorbers=tuple(Absorber(omega=float(w), mass=float(m)) for w, m in absorbers))
    return design.with_axes({**design.axes, axis: loop})


def _regression_design():
    d = PAPER
    for axis, (b0, b1, abs_) in REGRESSION_GAINS.items():
        d = _with_axis(d, axis, b0, b1, abs_)
    return d


def _random_design(rng, axis, n, kind):
    """A seeded random loop on ``axis`` with ``n`` absorbers.

    ``kind``: 0 all gains positive (stable), 1 β1 < 0, 2 β0 < 0 (unstable), 3 the first
    absorber's mass (and stiffness) negative. Magnitudes log-uniform; absorber
    frequencies ≥ 5 % apart.
    """
    M = PAPER.vehicle.axis_inertia(axis)
    wn = 10 ** rng.uniform(0.0, 3.0)
    beta0 = M * wn**2 * 10 ** rng.uniform(-1.0, 1.0)
    beta1 = M * wn * 10 ** rng.uniform(-1.5, 0.5)
    while True:
        omegas = np.sort(wn * 10 ** rng.uniform(-1.0, 1.0, n))
        if n < 2 or np.min(omegas[1:] / omegas[:-1]) > 1.05:
            break
    masses = M * 10 ** rng.uniform(-1.0, 0.5, n)
    if kind == 3 and n:
        masses[0] = -masses[0]
    beta0, beta1 = (-beta0 if kind == 2 else beta0), (-beta1 if kind == 1 else beta1)
    return _with_axis(PAPER, axis, beta0, beta1, zip(omegas, masses, strict=True))


# --------------------------------------------------------------------------- references

def _reference_tf(design, axis) -> ct.TransferFunction:
    loop, M = design.axes[axis], design.vehicle.axis_inertia(axis)
    s = ct.tf("s")
    C = loop.beta0 + loop.beta1 * s
    for ab in loop.absorbers:
        C = C + ab.stiffness * s**2 / (s**2 + ab.omega**2)
    return C / (M * s**2)


def _python_control(design, axis, L):
    """(smallest phase margin °, crossovers rad/s, stability margin, gain margins) by python-control."""
    omegas = [ab.omega for ab in design.axes[axis].absorbers]
    gm, pm, sm, w180, wc, _ws = ct.stability_margins(L, returnall=True)
    genuine = [g for g, w in zip(np.atleast_1d(gm), np.atleast_1d(w180), strict=True)
               if w > 0 and not any(abs(w - o) <= 1e-6 * o for o in omegas)]
    pm, wc = np.atleast_1d(pm), np.atleast_1d(wc)
    return (float(np.min(pm)) if pm.size else math.inf, np.sort(wc),
            min(float(np.min(sm)) if np.size(sm) else math.inf, 1.0), genuine)


def _grid(design, axis, L_tf):
    """(smallest phase margin °, crossovers rad/s, min |1 + L|) on a dense grid."""
    loop, M = design.axes[axis], design.vehicle.axis_inertia(axis)
    closed = ct.feedback(L_tf, 1).poles()
    centres = [ab.omega for ab in loop.absorbers] + [abs(p) for p in closed if abs(p) > 0]
    delta = np.geomspace(1e-12, 0.1, 600)
    w = np.concatenate([np.geomspace(1e-3, 1e7, 200_001),
                        *(c * (1 + sg * delta) for c in centres for sg in (-1.0, 1.0))])
    w = np.unique(w)
    for ab in loop.absorbers:                              # never on a pole itself
        w = w[np.abs(w - ab.omega) > 1e-13 * ab.omega]
    C = loop.beta0 + 1j * loop.beta1 * w
    for ab in loop.absorbers:
        C = C - ab.stiffness * w**2 / (ab.omega**2 - w**2)
    L = C / (-M * w**2)
    lg = np.log(np.abs(L))
    pms, wcs = [], []
    for k in np.flatnonzero(np.sign(lg[:-1]) != np.sign(lg[1:])):
        t = lg[k] / (lg[k] - lg[k + 1])
        phase = np.angle(L[k]) + t * np.angle(L[k + 1] / L[k])
        pms.append(float(np.remainder(math.degrees(phase), 360.0)) - 180.0)
        wcs.append(float(w[k] + t * (w[k + 1] - w[k])))
    return (min(pms) if pms else math.inf, np.array(wcs),
            min(float(np.min(np.abs(1 + L))), 1.0))


def _assert_agree(design, axis):
    m = loop_margins(design, axis)
    L = _reference_tf(design, axis)
    ct_pm, ct_wc, ct_sm, ct_gm = _python_control(design, axis, L)
    g_pm, g_wc, g_sm = _grid(design, axis, L)
    where = f"{axis}, N = {len(design.axes[axis].absorbers)}: {design.axes[axis]}"
    assert m.phase_margin == pytest.approx(ct_pm, abs=0.1), where
    assert m.phase_margin == pytest.approx(g_pm, abs=0.1), where
    assert len(m.crossovers) == len(ct_wc) == len(g_wc), where
    np.testing.assert_allclose(m.crossovers, ct_wc, rtol=1e-6, err_msg=where)
    np.testing.assert_allclose(m.crossovers, g_wc, rtol=1e-4, err_msg=where)
    assert m.crossover == m.crossovers[int(np.argmin(m.phase_margins))]
    assert m.stability_margin == pytest.approx(ct_sm, abs=1e-3), where
    assert m.stability_margin == pytest.approx(g_sm, abs=1e-3), where
    assert m.stability_margin <= g_sm + 1e-9, where        # an infimum: never above a sample
    # Im L(jω) = −β1/(Mω): no genuine phase crossover, once python-control's are filtered
    assert ct_gm == [] and m.phase_crossovers == (), where
    assert math.isinf(m.gain_margin) and m.gain_margin_lower == 0.0, where
    return m


# --------------------------------------------------------------------------- tests

def test_regression_three_absorbers_has_a_positive_margin():
    design = _regression_design()
    expected = {"phi": (55.46, 254.0, 0.9291), "theta": (59.02, 240.8, 0.9754)}
    for axis, (pm, wc, sm) in expected.items():
        m = _assert_agree(design, axis)
        assert len(m.crossovers) == 1                      # a single gain crossover
        assert m.phase_margin == pytest.approx(pm, abs=0.01)
        assert m.crossover == pytest.approx(wc, abs=0.05)
        assert m.stability_margin == pytest.approx(sm, abs=1e-4)
        assert m.phase_margin > 0 and m.stability_margin > 0      # the hard check of checks.py


@pytest.mark.slow
def test_regression_three_absorbers_passes_the_check():
    design = _regression_design()
    chk = check_design(design)                             # 25 s: the N = 3 SymPy model
    for axis in ("phi", "theta"):
        c = chk.axes[axis]
        assert c.hurwitz_numeric and c.sampled_stable
        assert c.margins == lagged_margins(VdvaAxis(design, axis), design.vehicle.axis_inertia(axis),
                                           vehicle_loop(design))
        assert c.margins.phase_margin > 0 and c.margins.stability_margin > 0
        assert not any(f.startswith(f"{axis}:") and "stability margin" in f
                       for f in chk.failures())


@pytest.mark.slow
def test_regression_case_tuned_afresh():
    start = PAPER
    J = PAPER.vehicle.inertia
    for axis, omegas, j in (("phi", (100.0, 130.0, 160.0), J[0]),
                            ("theta", (80.0, 110.0, 140.0), J[1])):
        start = _with_axis(start, axis, PAPER.axes[axis].beta0, PAPER.axes[axis].beta1,
                           [(w, j / 2) for w in omegas])
    design = tune(start, "optimal").design
    chk = check_design(design)
    for axis in ("phi", "theta"):
        m = _assert_agree(design, axis)
        assert m.phase_margin > 0 and m.stability_margin > 0
        assert not any(f.startswith(f"{axis}:") and "stability margin" in f
                       for f in chk.failures())


@pytest.mark.parametrize("n", [1, 2, 3])
def test_random_loops_agree_with_python_control_and_a_grid(n):
    rng = np.random.default_rng(900 + n)
    stable = []
    for axis in AXES:
        for kind in (0, 1 + int(rng.integers(2))):
            design = _random_design(rng, axis, n, kind)
            _assert_agree(design, axis)
            stable.append(bool(np.max(np.linalg.eigvals(loop_matrices(design, axis)[0]).real) < 0))
    assert stable.count(True) == len(AXES) and stable.count(False) == len(AXES)


@pytest.mark.slow
@pytest.mark.parametrize("n", [0, 1, 2, 3, 4])
def test_random_sweep(n):
    rng = np.random.default_rng(1000 + n)
    for trial in range(60):
        axis = AXES[trial % len(AXES)]
        _assert_agree(_random_design(rng, axis, n, trial % 4), axis)


def test_paper_design_every_axis():
    for axis in AXES:
        m = _assert_agree(PAPER, axis)
        assert m.phase_margin > 0 and 0 < m.stability_margin <= 1.0


@pytest.mark.parametrize("n", [0, 1, 2, 3])
def test_polynomials_are_the_models_loop(n):
    """N + D is the model's characteristic polynomial; N/D is the model's L at sample points."""
    rng = np.random.default_rng(70 + n)
    for axis in ("x", "phi"):
        design = _random_design(rng, axis, n, 0)
        lp = loop_polynomials(design, axis)
        powers = lp.scale ** -np.arange(len(lp.den))
        closed = (lp.num + lp.den) * powers                # back to s, lowest power first
        np.testing.assert_allclose(closed[::-1] / closed[-1],
                                   characteristic_coefficients(design, axis), rtol=1e-9)
        # L = 1/(M s² G) − 1 with G = E/F of the model's state space
        M = design.vehicle.axis_inertia(axis)
        w = np.array(lp.features) * 1.37
        G = axis_statespace(design, axis)(1j * w)[0, 0]
        np.testing.assert_allclose(lp(w), 1.0 / (M * (1j * w) ** 2 * G) - 1.0, rtol=1e-6)


def test_absorber_poles_are_not_crossings():
    """At ±jΩ_k |L| = ∞ and python-control sees phase crossings; vdva sees none."""
    design = _regression_design()
    lp = loop_polynomials(design, "theta")
    _gm, _pm, _sm, w180, _wc, _ws = ct.stability_margins(_reference_tf(design, "theta"),
                                                          returnall=True)
    omegas = np.array(lp.omegas)
    assert any(np.min(np.abs(w - omegas) / omegas) < 1e-6 for w in np.atleast_1d(w180))
    for o in omegas:
        assert np.all(np.abs(lp(o * (1 + np.array([-1e-9, 1e-9])))) > 1e6)
    m = loop_margins(design, "theta")
    assert m.phase_crossovers == () and math.isinf(m.gain_margin)


@pytest.mark.parametrize("gain", [0.5, 2.0, 20.0])
def test_genuine_phase_crossovers_give_the_gain_margins(gain):
    """The gain-margin path, on a loop that has phase crossovers (axis loops have none):
    L = 4K/((s + 1)⁴(s² + 4)), a pole pair at ±2j and ∠L = −180° at ω = 1 (gain margin
    3/K), given as polynomials with an even D by multiplying through by (s − 1)⁴."""
    s = ct.tf("s")
    L = 4 * gain / ((s + 1) ** 4 * (s**2 + 4))
    extra = np.poly([1.0, 1.0, 1.0, 1.0])                       # (s − 1)⁴
    num = np.polymul(np.asarray(L.num[0][0], float), extra)[::-1]
    den = np.polymul(np.asarray(L.den[0][0], float), extra)[::-1]
    lp = LoopPolynomials(num=np.concatenate([num, np.zeros(len(den) - len(num))]), den=den,
                         scale=1.0, omegas=(2.0,), features=(1.0, 2.0, gain))
    m = polynomial_margins(lp)
    assert m.phase_crossovers == pytest.approx((1.0,), rel=1e-12)
    assert (m.gain_margin if gain < 3 else m.gain_margin_lower) == pytest.approx(3 / gain)
    gm, pm, sm, w180, wc, _ws = ct.stability_margins(L, returnall=True)
    keep = [(g, w) for g, w in zip(gm, w180, strict=True) if w > 0 and abs(w - 2.0) > 1e-6]
    assert keep                                                 # the path is exercised
    np.testing.assert_allclose(m.phase_crossovers, sorted(w for _g, w in keep), rtol=1e-8)
    gms = [g for g, _w in keep]
    assert m.gain_margin == pytest.approx(min((g for g in gms if g > 1), default=math.inf))
    assert m.gain_margin_lower == pytest.approx(max((g for g in gms if g < 1), default=0.0))
    if np.size(pm):
        assert m.phase_margin == pytest.approx(float(np.min(pm)), abs=1e-6)
    np.testing.assert_allclose(m.crossovers, np.sort(wc), rtol=1e-8)
    assert m.stability_margin == pytest.approx(min(float(np.min(sm)), 1.0), abs=1e-6)


def test_sensitivity_peak_is_the_inverse_stability_margin():
    m = loop_margins(PAPER, "z")
    assert m.sensitivity_peak == pytest.approx(1.0 / m.stability_margin)
