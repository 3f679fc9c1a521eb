"""Processor-in-the-loop for absorbers that follow the rotor speed (``source = "rotor"``, issue 13).

The paper's design with every absorber following one rotor speed over Ω(1 ± 30 %)
(:func:`~vdva_design.pipeline.adaptive_comparison.rotor_driven_variant`), flown on the
paper's scenario 1 with every disturbance frequency ramping ±20 %/s over ±30 % from 0.5 s
(``paper-1-moving`` brought forward, so that the recording, started from rest as the step
is, sees the rotor speed move): the step takes the rotor speed the sampled loop fed it,
record by record, on the emulated Cortex-M4F as in the host build. Needs arm-none-eabi-gcc,
qemu-system-arm and gcc (skipped without them, failed when ``CI`` is set).
"""

from __future__ import annotations

import shutil
import subprocess
from dataclasses import replace

import numpy as np
import pytest
from click.testing import CliRunner
from codegen_support import CARRIED_RTOL, require_tool

from vdva_design.cli import main
from vdva_design.codegen.ctypes_step import CompiledStep, build_shared, make
from vdva_design.codegen.firmware import (
    PIL_RTOL,
    PilVectors,
    compare_outputs,
    encode_inputs,
    host_outputs,
    output_full_scale,
    run_pil,
    write_firmware,
)
from vdva_design.codegen.firmware_files import harness_source, reads_rotor_speed
from vdva_design.codegen.generate import generate, write_code
from vdva_design.config import design_to_toml
from vdva_design.design import paper_design
from vdva_design.pipeline.adaptive_comparison import rotor_driven_variant
from vdva_design.scenarios.parse import get_scenario
from vdva_design.sim.pil_recording import record_pil_vectors

pytestmark = pytest.mark.tools

STEPS = 10_000


def _design():
    return rotor_driven_variant(paper_design(), 0.3)


def _ramping_scenario():
    """``paper-1-moving`` with its disturbances from 0.2 s and their ramps from 0.5 s to 10 s."""
    sc = get_scenario("paper-1-moving")
    return replace(sc, metrics_window=(0.0, 10.0), disturbances=tuple(
        replace(d, start=0.2, frequency=replace(d.frequency, start=0.5, stop=10.0))
        for d in sc.disturbances))


@pytest.fixture(scope="module")
def vectors():
    return record_pil_vectors(_design(), _ramping_scenario(), duration=STEPS / 1000.0)


def _firmware(tmp_path_factory, vectors, specialise):
    require_tool("arm-none-eabi-gcc")
    require_tool("qemu-system-arm")
    require_tool("gcc")
    code = generate(_design(), precision="float", check=False, specialise=specialise)
    folder = tmp_path_factory.mktemp("pil_rotor") / "gen"
    write_code(code, folder)
    write_firmware(folder, code, vectors)
    return code, folder, run_pil(folder)


@pytest.fixture(scope="module")
def pil(tmp_path_factory, vectors):
    return _firmware(tmp_path_factory, vectors, False)


@pytest.fixture(scope="module")
def pil_specialised(tmp_path_factory, vectors):
    return _firmware(tmp_path_factory, vectors, True)


def _assert_matches_the_host_build(code, folder, result, vectors):
    """Step by step within PIL_RTOL, statuses identical; carried within CARRIED_RTOL, statuses
    identical (as tests/test_pil.py asks of the fixed design)."""
    scale = output_full_scale(code.design)
    step_by_step = compare_outputs(result, host_outputs(folder, code.interface, vectors,
                                                        states=result.states), scale)
    assert step_by_step.passed, step_by_step
    assert max(step_by_step.max_rel_error, step_by_step.state_rel_error) <= PIL_RTOL
    carried = compare_outputs(result, host_outputs(folder, code.interface, vectors), scale,
                              rtol=CARRIED_RTOL)
    assert carried.status_mismatches == 0 and carried.max_rel_error <= CARRIED_RTOL, carried


def test_recording_carries_the_rotor_speed_the_sampled_loop_fed(vectors, tmp_path):
    """The rotor speed moves over the recording, and the host double build of the step,
    started from rest and fed the recorded (y, r, w), applies the sampled controller's
    wrench to 1e-9 of full scale (bit for bit, measured); fed each period's speed one period
    late, it does not (so the alignment is tested)."""
    require_tool("gcc")
    w = vectors.rotor_speed
    assert w.shape == (STEPS,) and w[0] == pytest.approx(5.0) and w.max() > 1.25 * 5.0
    code = generate(_design(), precision="double", check=False, rotors=False)
    write_code(code, tmp_path)
    step = CompiledStep(build_shared(tmp_path), code.interface)
    scale = output_full_scale(code.design)[:4]

    def replay(speeds):
        xi, out = np.zeros(len(code.interface.state_names)), np.zeros((STEPS, 4))
        for k in range(STEPS):
            out[k], xi, _, _ = step(vectors.measurement[k], vectors.setpoint[k], xi,
                                    rotor_speed=speeds[k])
        return np.max(np.abs(out - vectors.wrench) / scale)

    assert replay(w) <= 1e-9
    assert replay(np.concatenate([w[:1], w[:-1]])) > 1e-3


def test_qemu_run_matches_the_host_build(pil, vectors):
    """Every step ran with its rotor speed; step by step the outputs agree to PIL_RTOL of full
    scale and the states to PIL_RTOL of their peaks, statuses identical; with the state
    carried by each build, statuses identical and the outputs within CARRIED_RTOL. Measured:
    3.3e-6 step by step; carried, identical for the first 412 steps, then 1.2e-4; the rotor
    forces clip (status bit 9) on 90 % of the steps, identically."""
    code, folder, result = pil
    assert code.interface.rotor_speed and reads_rotor_speed((folder / "firmware" / "main.c").read_text())
    assert (folder / "firmware" / "inputs.bin").stat().st_size == STEPS * 25 * 4
    assert result.steps == STEPS and np.isfinite(result.outputs).all()
    _assert_matches_the_host_build(code, folder, result, vectors)
    assert result.instructions_per_step > 0
    print(f"rotor-driven step, emulated Cortex-M4F instructions per step: "
          f"{result.instructions_per_step:.2f}")


def test_the_emulated_step_uses_the_rotor_speed(pil, vectors, tmp_path):
    """The speed reaches the emulated step: the same records at a constant nominal speed
    give other outputs (19 N apart measured: a harness that dropped it would not see the
    ramp)."""
    _, folder, result = pil
    copy = tmp_path / "gen"
    shutil.copytree(folder, copy, ignore=shutil.ignore_patterns("build"))
    constant = run_pil(copy, replace(vectors, rotor_speed=np.full(STEPS, vectors.rotor_speed[0])))
    assert constant.steps == STEPS
    assert np.max(np.abs(constant.outputs - result.outputs)) > 1e-2


def test_specialised_qemu_run_matches_the_host_build(pil_specialised, vectors):
    """``--specialise``: the step without a parameter struct, still taking the rotor speed."""
    code, folder, result = pil_specialised
    assert code.interface.specialised and code.interface.rotor_speed
    text = (folder / "firmware" / "main.c").read_text()
    assert "_params" not in text and "records[k].rotor_speed" in text
    _assert_matches_the_host_build(code, folder, result, vectors)


def test_vectors_must_match_the_step(vectors, tmp_path):
    """Vectors without a rotor speed for a step that takes one (and the other way round),
    or with a speed per row missing, are refused before anything is written."""
    code = generate(_design(), precision="float", check=False)
    fixed = generate(paper_design(), precision="float", check=False)
    bare = PilVectors(measurement=vectors.measurement[:3], setpoint=vectors.setpoint[:3])
    with pytest.raises(ValueError, match="the vectors need rotor_speed"):
        write_firmware(tmp_path / "a", code, bare)
    with pytest.raises(ValueError, match="takes no rotor speed"):
        write_firmware(tmp_path / "b", fixed, replace(bare, rotor_speed=np.ones(3)))
    with pytest.raises(ValueError, match="needs 3 rotor speeds"):
        encode_inputs(replace(bare, rotor_speed=np.ones(2)))
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()
    assert len(encode_inputs(replace(bare, rotor_speed=np.ones(3)))) == 3 * 25 * 4
    assert not reads_rotor_speed(harness_source("vdva"))
    assert reads_rotor_speed(harness_source("vdva", rotor_speed=True))


def test_cli_writes_a_rotor_firmware_folder_that_builds(tmp_path):
    """``vdva codegen --target cortex-m4f`` on a rotor-driven design: the firmware folder, its
    records with the rotor speed, an image that links."""
    cc = require_tool("arm-none-eabi-gcc")
    config = tmp_path / "rotor.toml"
    config.write_text(design_to_toml(_design()), encoding="utf-8")
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["codegen", str(config), "--target", "cortex-m4f",
                                    "--out", str(out)])
    assert res.exit_code == 0, res.output
    fw = out / "firmware"
    assert reads_rotor_speed((fw / "main.c").read_text())
    assert (fw / "inputs.bin").stat().st_size == STEPS * 25 * 4
    assert "paper-1-moving, sampled, t = 20 s" in res.output      # the ramp: a moving speed
    speeds = np.frombuffer((fw / "inputs.bin").read_bytes(), "<f4").reshape(STEPS, 25)[:, 24]
    assert speeds.min() < 0.95 * speeds.max()
    make(fw, "firmware", cc=cc)
    assert (fw / "build" / "vdva_firmware.elf").stat().st_size > 0


@pytest.mark.parametrize("which", ["pil", "pil_specialised"])
def test_make_compare_judges_the_rotor_driven_run(which, request):
    """The firmware folder's own judge (check.c, records with the rotor speed; with and without
    the parameter struct) passes the run that run_pil made, as compare_outputs does."""
    _, folder, _ = request.getfixturevalue(which)
    run = subprocess.run(["make", "-s", "-C", str(folder / "firmware"), "compare"],
                         capture_output=True, text=True, check=False)
    assert run.returncode == 0 and "vdva PIL: PASS (exit status 0)" in run.stdout, run.stdout + run.stderr
