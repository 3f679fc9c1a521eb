"""The C cost of a controller's law (issue 14: C instructions per step of each controller)."""

from __future__ import annotations

import pytest
from codegen_support import require_tool

from vdva_design.codegen.build_costs import BUILDS, build_costs
from vdva_design.codegen.law_cost import law_instructions
from vdva_design.design import paper_design
from vdva_design.model.baseline_law import baseline_law_step, baseline_parameters
from vdva_design.model.discrete_controller import law_step
from vdva_design.model.rotors import embedded_parameters
from vdva_design.sim.baseline_flight import baseline_laws

pytestmark = pytest.mark.tools


def test_law_cost_is_deterministic_and_inside_the_whole_step():
    """Two counts are equal (callgrind is exact); vdva's law costs less than the whole
    specialised wrench-only step that runs it behind the guards, and more than half of it."""
    require_tool("gcc")
    require_tool("valgrind")
    design = paper_design()
    law, p = law_step(design), embedded_parameters(design, rotors=False)
    first, again = law_instructions(law, p), law_instructions(law, p)
    assert first == again and first > 0
    whole = build_costs(design, builds=[b for b in BUILDS if b.specialise and not b.rotors])[0]
    assert 0.5 * whole.host_double < first < whole.host_double


def test_a_notch_costs_more_than_the_pid_it_wraps():
    """pid-notch is the PID plus a biquad on every axis: more instructions than the PID."""
    require_tool("gcc")
    require_tool("valgrind")
    design = paper_design()
    law = baseline_law_step(design)
    cost = {n: law_instructions(law, baseline_parameters(design, baseline_laws(design, n)))
            for n in ("pid", "pid-notch")}
    assert cost["pid"] < cost["pid-notch"]
