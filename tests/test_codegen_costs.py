"""The cost of a step in each build: the emulated Cortex-M4F figures and their report rows."""

from __future__ import annotations

import numpy as np
import pytest
from codegen_support import require_tool

from vdva_design.codegen.build_costs import (
    BUILDS,
    CLOCK_HZ,
    BuildCost,
    build_costs,
    microseconds,
    near_hover_vectors,
)
from vdva_design.design import paper_design
from vdva_design.report.code_section import code_section
from vdva_design.report.inputs import CodeSummary


def test_microseconds_is_one_cycle_an_instruction_at_168_mhz():
    assert CLOCK_HZ == 168e6
    assert microseconds(168) == pytest.approx(1.0)
    assert microseconds(1000, clock_hz=1e9) == pytest.approx(1.0)
    assert microseconds(None) is None


def test_near_hover_vectors_are_the_host_drivers_inputs():
    v = near_hover_vectors(35, rotor_speed=300.0)
    k = np.arange(35)
    assert v.measurement.shape == v.setpoint.shape == (35, 12) and not v.setpoint.any()
    np.testing.assert_allclose(v.measurement[:, 0], 1e-4 * (k % 7))
    np.testing.assert_allclose(v.measurement[:, 3], 1e-5 * (k % 5))
    np.testing.assert_allclose(v.measurement[:, 8], -1e-4 * (k % 3))
    assert np.count_nonzero(v.measurement[:, [1, 2, 4, 5, 6, 7, 9, 10, 11]]) == 0
    assert (v.rotor_speed == 300.0).all() and near_hover_vectors(3).rotor_speed is None


def _summary(emulated):
    builds = [BuildCost(build=b, operations=300, host_double=700.0, host_float=600.0,
                        arm_text_step=2000, arm_stack_step=120, emulated=e)
              for b, e in zip(BUILDS, emulated, strict=True)]
    return CodeSummary(link="../codegen/", prefix="vdva", precision="double", rate=1000.0,
                       files=["vdva.c"], operations=300, builds=builds)


def test_report_states_emulated_instructions_and_microseconds():
    text = "\n".join(code_section(_summary([894.1, 678.6, 612.6])))
    assert "emulated Cortex-M4F instructions per step" in text
    assert "≈ 890 / ≈ 680 / ≈ 610" in text
    assert "5.3 / 4.0 / 3.6 µs" in text           # 890, 680, 610 instructions at 168 MHz
    assert "one cycle an instruction, a lower bound" in text


def test_report_leaves_the_emulated_rows_out_without_qemu():
    text = "\n".join(code_section(_summary([None, None, None])))
    assert "emulated" not in text and "µs" not in text


@pytest.mark.slow
def test_build_costs_emulate_every_build():
    """Every build runs under QEMU; the specialised, wrench-only build is the cheapest there
    as on the host."""
    for tool in ("gcc", "valgrind", "arm-none-eabi-gcc", "qemu-system-arm"):
        require_tool(tool)
    costs = build_costs(paper_design())
    emulated = [c.emulated for c in costs]
    assert all(e is not None and e > 100 for e in emulated)
    assert emulated[-1] < emulated[0] and costs[-1].host_double < costs[0].host_double
