"""The law rearranged for the C (codegen/law_order.py): the same values, another order."""

from __future__ import annotations

import re

import casadi as ca
import numpy as np
import pytest

from vdva_design.codegen.casadi_c import casadi_section
from vdva_design.codegen.generate import embedded_parameters, law_step
from vdva_design.codegen.law_order import (
    MAX_HOISTED_CALLS,
    flag_terms,
    libm_calls,
    ordered_law,
    place_outputs,
)
from vdva_design.design import paper_design


def test_flag_terms_decomposes_only_a_sum_of_bits_times_conditions():
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    terms = flag_terms(8 * (x < 1) + 16 * (y > 2) + 256 * (x != y))
    assert [b for b, _ in terms] == [8, 16, 256]
    assert flag_terms(3 * (x < 1)) is None                  # not a power of two
    assert flag_terms(8 * (x < 1) + 8 * (y < 1)) is None    # a bit twice
    assert flag_terms(8 * x) is None                        # not a condition
    assert flag_terms(8 * (x < 1) + y) is None


@pytest.fixture(scope="module")
def law():
    return law_step(paper_design(), name="vdva_cg_law")


def test_ordered_law_gives_the_laws_values(law):
    """Out and the next state identical, bit for bit, and Σ bit · condition = the law's flags,
    on seeded random inputs (the tilt and saturation conditions both ways)."""
    ordered = ordered_law(law)
    fn, place = ordered.function, ordered.placement
    assert fn.name_out()[:3] == ["calls", "xi_free", "conds"] and ordered.flag_bits == [8, 16, 32, 64, 256]
    rng = np.random.default_rng(3)
    n_xi = law.size1_in(2)
    p = embedded_parameters(paper_design(), rotors=False)[:law.size1_in(3)]
    seen = set()
    for _ in range(60):
        y, r = rng.normal(0, 0.8, 12), rng.normal(0, 2, 12)
        xi = rng.normal(0, 0.3, n_xi)
        out, xi_next, flags = (np.asarray(v).ravel() for v in law(y, r, xi, p))
        got = [np.asarray(v).ravel() for v in fn(y, r, xi, p)]
        res = {0: np.full(4, np.nan), 1: np.full(n_xi, np.nan)}
        bits = 0
        for values, where in zip(got, place, strict=True):
            if where is None:
                continue
            if where[0] == "bits":
                bits |= sum(b for b, v in zip(where[1], values, strict=True) if v != 0)
                continue
            res[where[0]][list(where[1])] = values
        np.testing.assert_array_equal(res[0], out)
        np.testing.assert_array_equal(res[1], xi_next)
        assert bits == int(flags[0])
        seen.add(bits)
    assert len(seen) > 3          # several status combinations visited


def test_place_outputs_drops_the_calls_and_returns_the_bits(law):
    ordered = ordered_law(law)
    raw = casadi_section([ordered.function], "vdva_cg", "double", trusted=(0,))
    section = place_outputs(raw, 0, ordered.placement)
    body = section[section.index("static int casadi_f0("):]
    assert "return (int)bits;" in body and "unsigned int bits = 0u;" in body
    assert body.count("bits |=") == 5
    assert "res[2]" not in body and "res[3]" not in body and "res[4]" not in body
    stored = {int(k) for k in re.findall(r"res\[1\]\[(\d+)\]=", body)}
    assert stored == set(range(16))
    with pytest.raises(RuntimeError, match="no \\(void\\)iw line"):
        place_outputs(raw.replace("(void)iw; (void)w; (void)mem;", ""), 0, ordered.placement)


def test_many_libm_calls_are_not_hoisted():
    x = ca.SX.sym("x", MAX_HOISTED_CALLS + 1)
    xi = ca.SX.sym("xi", 2)
    out = ca.vertcat(ca.sum1(ca.cos(x)), 0, 0, 0)
    law = ca.Function("l", [x, xi], [out, xi + ca.sin(x[0]), 8 * (x[0] < 1)], ["y", "xi"],
                      ["out", "xi_next", "flags"])
    assert len(libm_calls(law.call(law.sx_in()))) == MAX_HOISTED_CALLS + 2
    assert ordered_law(law).function.size1_out(0) == 0
