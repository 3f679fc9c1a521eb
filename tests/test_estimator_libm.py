"""Moving and estimated absorbers without libm (issue 26): the series' proved bounds against the
exact map over seeded inputs, and the generated objects' math-library symbols."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from codegen_support import require_tool
from test_estimated_absorbers import estimated

from vdva_design.codegen.code_metrics import ARM_CFLAGS, libm_symbols, undefined_symbols
from vdva_design.codegen.generate import generate, write_code
from vdva_design.design import paper_design
from vdva_design.model.frequency_estimator import sogi_advance
from vdva_design.model.small_angle import (
    TRUNCATION,
    AngleSpan,
    cos_sin,
    rotation_bound,
    sogi_map_bound,
)

N = 100_000
ULP = 2.0 ** -52


def _exact_map(k, tau, x, v, last):
    """The SOGI's exact map by its closed form with libm (expm1, sin, cos), float-robust grouping."""
    a, b = -0.5 * k, np.sqrt(1.0 - 0.25 * k * k)
    em1 = np.expm1(a * tau)
    ea = 1.0 + em1
    sh, ch = np.sin(0.5 * b * tau), np.cos(0.5 * b * tau)
    cb, sb = 1.0 - 2.0 * sh * sh, 2.0 * sh * ch / b
    h = -em1 + 2.0 * ea * sh * sh + a * ea * sb
    dv = v - last
    y0, y1 = x[0], x[1] - k * v
    psi1, psi2 = -h / tau, (ea * sb + k * h) / tau
    return (ea * (cb + a * sb) * y0 - ea * sb * y1 - psi1 * k * dv,
            ea * sb * y0 + ea * (cb - a * sb) * y1 + k * (v + dv) - psi2 * k * dv)


def test_the_chebyshev_identity_behind_the_sogi_bound():
    """q_n of M^n = p_n I + q_n M is U_{n-1}(-k/2) (SymPy, n ≤ 12), so |q_n| ≤ n on 0 < k < 2."""
    k = sp.symbols("k", positive=True)
    p, q = [sp.Integer(1)], [sp.Integer(0)]
    for n in range(12):
        p, q = [*p, -q[-1]], [*q, sp.expand(p[-1] - k * q[-1])]
        assert sp.expand(q[n + 1] - sp.chebyshevu(n, -k / 2)) == 0
    grid = np.linspace(1e-3, 2.0 - 1e-3, 401)
    for n in range(1, 13):
        assert np.abs(sp.lambdify(k, q[n])(grid)).max() <= n + 1e-12


@pytest.mark.parametrize("precision", ["double", "float"])
@pytest.mark.parametrize("tau_max", [0.0065, 0.03, 0.3, 0.5 * math.pi])
def test_the_series_map_is_the_exact_map_within_its_bound(tau_max, precision):
    """1e5 seeded (k, τ, state, input) over 0 < k < 2 and the declared 0 < τ ≤ τ_max: the series
    map within its proved bound (small_angle.sogi_map_bound) of the exact map, plus the two
    evaluations' double rounding; cos, sin within rotation_bound. In double the bound is below
    the rounding: the series are the exact map to a few ulps."""
    rng = np.random.default_rng(2626)
    span = AngleSpan(tau_max=tau_max, precision=precision)
    k = rng.uniform(1e-3, 2.0 - 1e-3, N)
    tau = tau_max * rng.uniform(1e-3, 1.0, N)
    x = rng.normal(size=(2, N)) * rng.choice([1e-3, 1.0, 30.0], N)
    v = rng.normal(size=N) * rng.choice([1e-3, 1.0, 30.0], N)
    last = v * (1.0 + tau * rng.normal(size=N))
    got = np.array(sogi_advance(k, tau, x, v, last, span))
    want = np.array(_exact_map(k, tau, x, v, last))
    y = (x[0], x[1] - k * v)
    bound = sogi_map_bound(k, tau, span.sogi_terms(), y, v - last)
    rounding = 64.0 * ULP * (np.abs(x[0]) + np.abs(x[1]) + 2.0 * k * (np.abs(v) + np.abs(last)))
    assert np.all(np.abs(got - want) <= bound + rounding)
    if precision == "double":
        scale = np.abs(y[0]) + np.abs(y[1]) + k * np.abs(v - last)
        assert np.all(bound <= 5.0 * TRUNCATION["double"] * scale)      # (1 + k) τ ≤ 3 π/2
    c, s = cos_sin(tau, span)
    limit = rotation_bound(tau_max, span.rotation_terms()) + 4.0 * ULP
    assert np.abs(c - np.cos(tau)).max() <= limit and np.abs(s - np.sin(tau)).max() <= limit


def _objects(tmp_path, design, precision):
    code = generate(design, precision=precision, rotors=False, specialise=True, check=False)
    folder = tmp_path / f"{len(list(tmp_path.iterdir()))}"
    write_code(code, folder)
    return folder / "vdva.c", folder


@pytest.mark.parametrize("target", ["host", "cortex-m4f"])
def test_estimated_absorbers_call_no_libm_beyond_the_fixed_step(tmp_path, target):
    """Like-for-like build (specialised, wrench only): the math-library symbols of the object
    with every absorber estimated are those of the fixed absorbers' step (the attitude law's),
    on the host (double, -O2) and on the Cortex-M4F (float, -Os): no cos, sin, expm1, ceil of
    their own."""
    cc, nm, flags, precision = (("gcc", "nm", ("-O2",), "double") if target == "host" else
                                ("arm-none-eabi-gcc", "arm-none-eabi-nm", ARM_CFLAGS, "float"))
    require_tool(cc)
    found = {}
    for name, design in (("fixed", paper_design()), ("estimated", estimated(paper_design()))):
        src, folder = _objects(tmp_path, design, precision)
        found[name] = libm_symbols(undefined_symbols(src, flags, cc=cc, nm=nm, include=folder))
    assert found["estimated"] <= found["fixed"], found
    assert not {s for s in found["estimated"] if s.rstrip("f") in ("expm1", "ceil")}
