"""One layout per vector and one status registry: the step's p and xi are declared once
(``model/layout.py``), every bit of the status word once (``model/status_word.py``), and the
registry covers exactly the bits the step (and so the generated C) can set."""

from __future__ import annotations

import re
from dataclasses import replace

import numpy as np
import pytest

from vdva_design.codegen.generate import generate, interface
from vdva_design.design import AXES, paper_design
from vdva_design.model.baseline_law import baseline_parameter_names, baseline_parameters
from vdva_design.model.discrete_controller import initial_state, parameter_names, state_names, step_parameters
from vdva_design.model.layout import (
    LIMITS,
    VEHICLE,
    embedded_layout,
    filter_fields,
    state_layout,
    step_layout,
)
from vdva_design.model.rotors import embedded_step
from vdva_design.model.status_word import STATUS_MEANINGS, STATUS_WORD, status_bit, step_status_bits
from vdva_design.pipeline.scenario_run import decode_status


def _moving(design, axes, source):
    """``design`` with the absorbers of ``axes`` moving (``source``) over Ω(1 ± 0.3)."""
    def move(ab):
        extra = {"harmonic": 2.0} if source == "rotor" else {}
        return replace(ab, source=source, omega_min=0.7 * ab.omega, omega_max=1.3 * ab.omega, **extra)
    return design.with_axes({a: replace(design.axes[a], absorbers=tuple(map(move, design.axes[a].absorbers)))
                             if a in axes else design.axes[a] for a in AXES})


def _designs():
    p = paper_design()
    return {"paper": p, "no-filter": replace(p, controller=replace(p.controller, attitude_reference="none")),
            "rotor": _moving(p, ("x", "psi"), "rotor"), "estimate": _moving(p, ("z",), "estimate"),
            "both": _moving(_moving(p, ("x",), "rotor"), ("z",), "estimate"),
            "no-absorbers": p.without_absorbers()}


DESIGNS = _designs()


@pytest.mark.parametrize("name", DESIGNS)
def test_each_vector_is_its_layout(name):
    d = DESIGNS[name]
    p, xi = step_layout(d), state_layout(d)
    assert parameter_names(d) == list(p.names) and len(set(p.names)) == len(p)
    assert state_names(d) == list(xi.names) and len(set(xi.names)) == len(xi)
    np.testing.assert_array_equal(step_parameters(d), p.values(d))
    np.testing.assert_array_equal(initial_state(d), np.zeros(len(xi)))
    assert embedded_layout(d).names[:len(p)] == p.names
    for f in (*p.fields, *xi.fields):       # every entry says what it is and in what unit
        assert f.meaning and f.unit and f.symbol, f.name
    for group in [(a, k) for a in AXES for k in range(len(d.axes[a].absorbers))]:
        assert {"eta", "rate"} <= set(xi.block(list(xi.names), group))


@pytest.mark.parametrize("name", ["paper", "no-filter"])
def test_the_baseline_shares_the_frame_fields(name):
    d = DESIGNS[name]
    frame = VEHICLE + filter_fields(d) + LIMITS
    n = len(frame)
    assert tuple(baseline_parameter_names(d)[:n]) == frame.names
    np.testing.assert_array_equal(baseline_parameters(d, {})[:n], frame.values(d))
    assert set(frame.names) <= set(step_layout(d).names)


def test_a_positive_field_is_one_the_guard_refuses_at_zero():
    d = DESIGNS["rotor"]
    layout = step_layout(d)
    step = embedded_step(d, rotors=False)
    bit = 1 << status_bit("parameters_nonfinite").bit
    for n in layout.positive_names():
        p = layout.values(d)
        p[layout.index(n)] = 0.0
        status = int(step(np.zeros(12), np.zeros(12), initial_state(d), p, 1.0)[2])
        assert status & bit, n


def test_the_registry_declares_each_bit_once():
    bits = [b.bit for b in STATUS_WORD]
    assert bits == sorted(set(bits))
    for key in ("name", "macro", "meaning"):
        values = [getattr(b, key) for b in STATUS_WORD]
        assert len(set(values)) == len(values), key


def _driven_bits(design) -> set[int]:
    """The bits the embedded step of ``design`` (rotors, rotor speed and estimators) raises
    when driven into each of its guards and limits."""
    step = embedded_step(design)
    layout = embedded_layout(design)
    p0, xi0 = layout.values(design), initial_state(design)

    def run(y=None, r=None, xi=None, p=None, w=1.0):
        y = np.zeros(12) if y is None else y
        r = np.zeros(12) if r is None else r
        return int(step(y, r, xi0 if xi is None else xi, p0 if p is None else p, w)[2])

    def at(vec, i, v):
        vec = vec.copy()
        vec[i] = v
        return vec

    z = np.zeros(12)
    words = [run(),                                         # estimators at rest: held, unlocked
             run(y=at(z, 0, np.nan)), run(r=at(z, 0, np.nan)), run(xi=at(xi0, 0, np.nan)),
             run(p=at(p0, layout.index("m"), np.nan)),
             run(p=at(p0, layout.index("arm_length"), -1.0)), run(w=np.nan),
             run(y=at(z, 0, 100.0)),                        # far off in x: θ* limited
             run(y=at(z, 3, 1.5)),                          # tilted: guard, torque, a rotor clipped
             run(y=at(z, 2, -1000.0)),                      # far below: thrust saturated
             run(y=at(z, 2, 1000.0))]                       # far above: the 0.1 m g floor
    seen = 0
    for w in words:
        seen |= w
    return {b for b in range(32) if seen >> b & 1}


def test_the_registry_covers_exactly_the_bits_the_step_sets():
    d = DESIGNS["both"]
    declared = step_status_bits(rotors=True, rotor_speed=True, estimators=True)
    assert _driven_bits(d) == set(declared)
    assert set(declared) == {b.bit for b in STATUS_WORD if b.part != "c"}
    # each reaches metrics.json's controller_status decoded by its registry meaning
    for bit in declared:
        assert decode_status(np.array([0, 1 << bit])) == [STATUS_MEANINGS[bit]]


@pytest.mark.parametrize("name", ["paper", "rotor", "estimate"])
def test_the_interface_declares_what_its_step_can_set(name):
    d = DESIGNS[name]
    bits = interface(d).status_bits
    assert bits == step_status_bits(rotors=True, rotor_speed=bool(d.rotor_absorbers()),
                                    estimators=bool(d.estimated_absorbers()))
    assert set(interface(d, rotors=False).status_bits) == set(bits) - {9, 10}


def test_the_generated_c_sets_only_declared_bits():
    code = generate(DESIGNS["rotor"], check=False)
    header, source = code.files["vdva.h"], code.files["vdva.c"]
    defined = {int(b): m for m, b in re.findall(r"#define VDVA_STATUS_(\w+) \(1u << (\d+)\)", header)}
    registry = {b.bit: b.macro for b in STATUS_WORD}
    assert defined == {b: registry[b] for b in (*code.interface.status_bits, status_bit("null_argument").bit)}
    used = set(re.findall(r"VDVA_STATUS_(\w+)", source + code.files["vdva_test.c"]))
    assert used <= set(registry.values())
