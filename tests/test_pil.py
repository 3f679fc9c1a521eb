"""Processor-in-the-loop: the generated float step on an emulated Cortex-M4F (QEMU mps2-an386).

10⁴ recorded measurement/setpoint pairs of the paper's disturbed hover (10 s at 1 kHz)
through the firmware under ``qemu-system-arm -icount shift=0`` and through the host build
of the same generated folder. These need arm-none-eabi-gcc (with newlib) and
qemu-system-arm: without them they skip, or fail when ``CI`` is set. The firmware is
built and run twice once per module (about 15 s in all).
"""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from click.testing import CliRunner
from codegen_support import CARRIED_RTOL, require_tool

from vdva_design.cli import main
from vdva_design.codegen.ctypes_step import make
from vdva_design.codegen.firmware import (
    PIL_RTOL,
    PilError,
    compare_outputs,
    host_outputs,
    output_full_scale,
    run_pil,
    write_firmware,
)
from vdva_design.codegen.generate import generate, write_code
from vdva_design.design import paper_design
from vdva_design.scenarios.parse import get_scenario
from vdva_design.sim.pil_recording import PIL_SCENARIO, record_pil_vectors
from vdva_design.sim.simulate import scenario_design
from vdva_design.tuning.resolve import design_fingerprint

pytestmark = pytest.mark.tools

STEPS = 10_000


@pytest.fixture(scope="module")
def pil(tmp_path_factory):
    require_tool("arm-none-eabi-gcc")
    require_tool("qemu-system-arm")
    require_tool("gcc")
    design = scenario_design(get_scenario(PIL_SCENARIO))
    code = generate(design, precision="float", check=False)
    folder = tmp_path_factory.mktemp("pil") / "gen"
    write_code(code, folder)
    vectors = record_pil_vectors(code.design)
    write_firmware(folder, code, vectors)
    first = run_pil(folder)
    second = run_pil(folder)
    return code, folder, vectors, first, second


def test_recording_is_the_sampled_flight(pil):
    """10⁴ pairs in the step's order: the emulated float step, started from rest as the
    sampled controller was, applies the wrench the double sampled controller applied to
    within 1e-2 of full scale (2.7e-3 measured, τ_θ: in an open-loop replay the float
    absorbers, undamped, drift from the double ones; a wrong input order gives O(1))."""
    code, _, vectors, result, _ = pil
    assert vectors.measurement.shape == vectors.setpoint.shape == (STEPS, 12)
    scale = output_full_scale(code.design)[:4]
    assert np.max(np.abs(result.outputs[:, :4] - vectors.wrench) / scale) <= 1e-2


def test_qemu_run_matches_the_host_build(pil):
    """Every step ran; step by step (each from the emulated state before it) the outputs agree
    to 1e-5 of full scale and the states to 1e-5 of their peaks; statuses identical; with the
    state carried by each build, statuses identical and the outputs within CARRIED_RTOL."""
    code, folder, vectors, result, _ = pil
    assert result.steps == STEPS and result.outputs.shape == (STEPS, code.interface.n_output)
    assert np.isfinite(result.outputs).all()
    scale = output_full_scale(code.design)
    step_by_step = compare_outputs(result, host_outputs(folder, code.interface, vectors,
                                                        states=result.states), scale)
    assert step_by_step.passed, step_by_step
    assert step_by_step.max_rel_error <= PIL_RTOL and step_by_step.state_rel_error <= PIL_RTOL
    carried = compare_outputs(result, host_outputs(folder, code.interface, vectors), scale,
                              rtol=CARRIED_RTOL)
    assert carried.status_mismatches == 0 and carried.max_rel_error <= CARRIED_RTOL, carried


def test_instructions_per_step_are_deterministic(pil):
    """A positive count, calibrated at 40 instructions a timer tick, identical in two runs."""
    *_, first, second = pil
    assert first.instructions_per_step > 0
    assert first.instructions_per_tick == pytest.approx(40.0, rel=1e-4)
    assert (first.ticks_step, first.ticks_empty) == (second.ticks_step, second.ticks_empty)
    assert first.instructions_per_step == second.instructions_per_step
    np.testing.assert_array_equal(first.outputs, second.outputs)
    assert "-icount" in first.command and "mps2-an386" in first.command
    print(f"emulated Cortex-M4F instructions per step: {first.instructions_per_step:.2f}")


def test_cli_writes_a_firmware_folder_that_builds(tmp_path):
    cc = require_tool("arm-none-eabi-gcc")
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["codegen", "--target", "cortex-m4f", "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert "float" in res.output
    # the target forces float on the (double) paper design: said, with both fingerprints
    double = design_fingerprint(paper_design())
    floated = design_fingerprint(generate(paper_design(), precision="float", check=False).design)
    assert double != floated
    assert ("generates float reals (the design's precision is double" in res.output
            and f"design fingerprint is {floated}, not {double}" in res.output)
    assert (out / "firmware" / "check.c").is_file() and "PASS or FAIL" in res.output
    fw = out / "firmware"
    assert {p.name for p in fw.iterdir()} >= {"main.c", "link.ld", "Makefile", "inputs.bin"}
    assert (fw / "inputs.bin").stat().st_size == STEPS * 24 * 4
    make(fw, "firmware", cc=cc)
    assert (fw / "build" / "vdva_firmware.elf").stat().st_size > 0


def test_cli_refuses_double_for_the_cortex_m4f(tmp_path):
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["codegen", "--target", "cortex-m4f", "--precision", "double",
                                    "--out", str(out)])
    assert res.exit_code == 2
    assert "error: --precision:" in res.output and "single precision" in res.output
    assert not out.exists()


def test_build_and_run_failures_are_clear_errors(pil, tmp_path):
    """A failing compiler and a malformed inputs.bin raise PilError naming the cause."""
    _, folder, *_ = pil
    copy = tmp_path / "gen"
    shutil.copytree(folder, copy, ignore=shutil.ignore_patterns("build"))
    with pytest.raises(PilError, match="building the firmware"):
        run_pil(copy, cc="false")
    (copy / "firmware" / "inputs.bin").write_bytes(b"x" * 10)
    with pytest.raises(PilError, match=r"exited with 2 \(inputs.bin is empty or not a whole number"):
        run_pil(copy)
