"""``make qemu`` judges the processor-in-the-loop run: PASS or FAIL, and its exit status.

The generated ``firmware/check.c`` (:mod:`vdva_design.codegen.pil_check`) runs the records of
``inputs.bin`` through the host build and compares the emulated ``outputs.bin`` with it. These
need arm-none-eabi-gcc (with newlib), qemu-system-arm and gcc: without them they skip, or fail
when ``CI`` is set. One firmware build and run of 2,000 recorded steps (a few seconds).
"""

from __future__ import annotations

import shutil
import struct
import subprocess

import pytest
from codegen_support import require_tool

from vdva_design.codegen.firmware import PilVectors, write_firmware
from vdva_design.codegen.firmware_files import HEADER_FIELDS
from vdva_design.codegen.generate import generate, write_code
from vdva_design.codegen.pil_check import CHECK_EXIT_CODES, check_source
from vdva_design.design import paper_design
from vdva_design.sim.pil_recording import record_pil_vectors

pytestmark = pytest.mark.tools

STEPS = 2000


def _make(folder, *args):
    return subprocess.run(["make", "-s", "-C", str(folder), *args], capture_output=True, text=True,
                          check=False)


@pytest.fixture(scope="module")
def judged(tmp_path_factory):
    """A generated float folder with firmware/, after one ``make qemu`` (from the top folder)."""
    for tool in ("arm-none-eabi-gcc", "qemu-system-arm", "gcc", "make"):
        require_tool(tool)
    code = generate(paper_design(), precision="float", check=False)
    full = record_pil_vectors(code.design)
    vectors = PilVectors(full.measurement[:STEPS], full.setpoint[:STEPS], source=full.source)
    folder = tmp_path_factory.mktemp("judge") / "gen"
    write_code(code, folder)
    write_firmware(folder, code, vectors)
    run = _make(folder, "qemu")
    return code, folder, run


def test_make_qemu_passes_on_the_real_run(judged):
    _, folder, run = judged
    assert run.returncode == 0, run.stdout + run.stderr
    assert "vdva PIL: PASS (exit status 0)" in run.stdout
    assert f"{STEPS} of {STEPS} steps run" in run.stdout
    assert (folder / "firmware" / "outputs.bin").stat().st_size > 0


def _output_offset(code, k: int, j: int) -> int:
    """Byte offset of output j of step k in outputs.bin (float32 after the uint32 header)."""
    return 4 * len(HEADER_FIELDS) + 4 * (k * code.interface.n_output + j)


@pytest.mark.parametrize("step, entry, delta", [(0, 0, 1e-3), (STEPS // 2, 2, 1e-4),
                                                (STEPS - 1, 7, 1e-2)])
def test_make_qemu_fails_on_a_corrupted_outputs_bin(judged, tmp_path, step, entry, delta):
    """One output of one step moved by more than 1e-5 of its full scale (20 N thrust,
    0.5 N·m torque, the rotor forces' limit): FAIL, exit status 1, make non-zero. QEMU is
    replaced by ``true`` so that ``make qemu`` judges the corrupted file."""
    code, folder, _ = judged
    copy = tmp_path / "gen"
    shutil.copytree(folder, copy)
    out = copy / "firmware" / "outputs.bin"
    blob = bytearray(out.read_bytes())
    off = _output_offset(code, step, entry)
    value = struct.unpack_from("<f", blob, off)[0]
    struct.pack_into("<f", blob, off, value + delta * max(1.0, abs(value)))
    out.write_bytes(bytes(blob))
    run = _make(copy, "qemu", "QEMU=true")
    assert run.returncode != 0
    assert "vdva PIL: FAIL (exit status 1)" in run.stdout, run.stdout
    assert f"worst step {step})" in run.stdout
    direct = subprocess.run([str(copy / "firmware" / "build" / "vdva_check")],
                            cwd=copy / "firmware", capture_output=True, text=True, check=False)
    assert direct.returncode == 1 and CHECK_EXIT_CODES[1].startswith("FAIL")


def test_a_changed_status_word_or_state_fails(judged, tmp_path):
    code, folder, _ = judged
    copy = tmp_path / "gen"
    shutil.copytree(folder, copy)
    out = copy / "firmware" / "outputs.bin"
    base = 4 * len(HEADER_FIELDS) + 4 * STEPS * code.interface.n_output
    for off, fmt, change in ((base + 4 * 7, "<I", lambda v: v ^ 1 << 6),
                             (base + 4 * STEPS + 4 * 3, "<f", lambda v: v + 1.0)):
        blob = bytearray((folder / "firmware" / "outputs.bin").read_bytes())
        struct.pack_into(fmt, blob, off, change(struct.unpack_from(fmt, blob, off)[0]))
        out.write_bytes(bytes(blob))
        run = _make(copy / "firmware", "compare")
        assert run.returncode != 0 and "FAIL (exit status 1)" in run.stdout, run.stdout


def test_a_malformed_or_missing_outputs_bin_is_exit_status_2(judged, tmp_path):
    _, folder, _ = judged
    copy = tmp_path / "gen"
    shutil.copytree(folder, copy)
    check = copy / "firmware" / "build" / "vdva_check"
    out = copy / "firmware" / "outputs.bin"
    out.write_bytes(out.read_bytes()[:-4])
    run = subprocess.run([str(check)], cwd=out.parent, capture_output=True, text=True, check=False)
    assert run.returncode == 2 and "malformed run" in run.stdout
    out.unlink()
    run = subprocess.run([str(check)], cwd=out.parent, capture_output=True, text=True, check=False)
    assert run.returncode == 2 and "outputs.bin missing" in run.stdout


def test_make_firmware_from_the_codegen_folder(judged, tmp_path):
    """``make firmware`` at the top builds firmware/'s image (no folder-named-target shadowing);
    without firmware/ it says how to get one and fails."""
    code, folder, _ = judged
    elf = folder / "firmware" / "build" / "vdva_firmware.elf"
    elf.unlink()
    run = _make(folder, "firmware")
    assert run.returncode == 0, run.stderr
    assert elf.stat().st_size > 0
    bare = tmp_path / "bare"
    write_code(code, bare)
    run = _make(bare, "firmware")
    assert run.returncode != 0 and "vdva codegen --target cortex-m4f" in run.stderr


def test_readme_documents_the_firmware_folder(judged):
    _, folder, _ = judged
    text = (folder / "README.md").read_text(encoding="utf-8")
    assert "`firmware/`" in text and "make qemu" in text and "PASS" in text


def test_check_source_follows_the_signature():
    """Specialised: no parameter struct; moving absorbers: the rotor speed in each record."""
    lean = check_source("q", [1.0] * 4, specialised=True, rotor_speed=True)
    assert "q_params" not in lean and "q_step(&state, &rec.meas, &rec.setp, rec.rotor_speed, &o)" in lean
    full = check_source("q", [1.0] * 8)
    assert "q_step(&params, &state, &rec.meas, &rec.setp, &o)" in full and "rotor_speed" not in full
