"""The specialised step (``vdva codegen --specialise``, issue 12): the design's parameters
compiled in, ``<prefix>_step(state, meas, setp, out)``.

Tested as the default build is: the same reference (the guarded CasADi step with the
design's parameters, rounded to the C real type), 1e-12 in double and 1e-4 in float on
seeded envelope inputs, NaN/±Inf in every combination of input groups, its own C self-test
with strict gcc and clang, the sanitizers and valgrind, float without double arithmetic on
the Cortex-M4F, and the emulated firmware against the host build.
"""

from __future__ import annotations

import itertools
import subprocess
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from codegen_support import TOL, envelope_inputs, force_scale, reference, rel_err, require_tool

from vdva_design.cli import main
from vdva_design.codegen.code_metrics import ARM_CFLAGS, measure
from vdva_design.codegen.ctypes_step import STRICT_CFLAGS, CompiledStep, build_shared, make
from vdva_design.codegen.firmware import (
    PIL_RTOL,
    compare_outputs,
    host_outputs,
    output_full_scale,
    run_pil,
    write_firmware,
)
from vdva_design.codegen.generate import generate, write_code
from vdva_design.design import paper_design
from vdva_design.model.rotors import embedded_parameters
from vdva_design.sim.pil_recording import record_pil_vectors

BUILDS = [(precision, rotors) for precision in ("double", "float") for rotors in (True, False)]


def _params(code) -> np.ndarray:
    """The parameters compiled in: the design's, rounded to the C real type."""
    p = embedded_parameters(code.design, rotors=code.interface.rotors)
    dtype = np.float32 if code.interface.precision == "float" else np.float64
    return p.astype(dtype).astype(np.float64)


def _as_seen(code, *arrays):
    dtype = np.float32 if code.interface.precision == "float" else np.float64
    return [np.asarray(a).astype(dtype).astype(np.float64) for a in arrays]


@pytest.fixture(scope="module", params=BUILDS, ids=[f"{p}-{'rotors' if r else 'wrench'}" for p, r in BUILDS])
def built(request, tmp_path_factory):
    require_tool("gcc")
    precision, rotors = request.param
    code = generate(paper_design(), precision=precision, rotors=rotors, check=False, specialise=True)
    folder = tmp_path_factory.mktemp("spec") / "gen"
    write_code(code, folder)
    return code, CompiledStep(build_shared(folder, folder / "build", cc="gcc"), code.interface), folder


def test_the_api_has_no_parameter_struct():
    code = generate(paper_design(), check=False, specialise=True)
    h, c = code.files["vdva.h"], code.files["vdva.c"]
    assert "uint32_t vdva_step(vdva_state *state, const vdva_measurement *meas" in h
    assert "void vdva_init(vdva_state *state);" in h and "#define VDVA_SPECIALISED 1" in h
    assert "vdva_params" not in h + c and "VDVA_N_PARAMS" not in h
    assert "params" not in c and "arg[3][" not in c              # nothing loaded, nothing checked
    assert " *   m = 0.98  (vehicle mass, kg)" in h                     # the values, documented
    default = generate(paper_design(), check=False)
    assert "#define VDVA_SPECIALISED 0" in default.files["vdva.h"]
    # folding the parameters leaves fewer operations than loading them
    assert code.step_operations < default.step_operations


def test_a_parameter_vector_is_refused(built):
    code, step, _ = built
    nxi = len(code.interface.state_names)
    assert step.default_params is None
    with pytest.raises(ValueError, match="specialised"):
        step(np.zeros(12), np.zeros(12), np.zeros(nxi), _params(code))


def test_equivalence_random_envelope(built):
    """10,000 seeded envelope inputs: within TOL of the reference with the design's
    parameters, finite, the same status word (float: a flag may flip at a threshold)."""
    code, step, _ = built
    n, nxi = 10_000, len(code.interface.state_names)
    Y, R, XI = _as_seen(code, *envelope_inputs(np.random.default_rng(12), n, nxi))
    p = _params(code)
    out, xi_next, status, forces = step.run_batch(Y, R, XI)
    ref = reference(code.function, Y, R, XI, p)
    tol = TOL[code.interface.precision]
    errors = {"out": rel_err(out, ref[0]), "xi_next": rel_err(xi_next, ref[1])}
    if code.interface.rotors:
        errors["forces"] = rel_err(forces, ref[3], force_scale(ref[0], p[-3], p[-2]))
    assert all(np.isfinite(a).all() for a in (out, xi_next, forces))
    assert max(errors.values()) <= tol, errors
    mismatched = np.count_nonzero(status != ref[2])
    assert mismatched <= (0 if code.interface.precision == "double" else n // 1000)
    for bit in (3, 4, 5, 6, 8):                     # the guards are visited
        assert np.count_nonzero(ref[2] & (1 << bit)) > n // 100, bit


def test_non_finite_inputs_in_every_combination(built):
    """NaN, +Inf, -Inf in every non-empty combination of (y, r, xi): finite outputs, the
    groups' flags exactly, the safe output u = m g, τ = 0 when y or r is bad, and the
    reference's outputs."""
    code, step, _ = built
    nxi = len(code.interface.state_names)
    rng = np.random.default_rng(13)
    p = _params(code)
    for combo in itertools.product([False, True], repeat=3):
        if not any(combo):
            continue
        for bad in (np.nan, np.inf, -np.inf):
            y, r, xi = (a[0] for a in envelope_inputs(rng, 1, nxi))
            for group, arr in enumerate((y, r, xi)):
                if combo[group]:
                    arr[rng.integers(arr.size)] = bad
            out, xi_next, status, forces = step(y, r, xi)
            assert np.isfinite(out).all() and np.isfinite(xi_next).all() and np.isfinite(forces).all()
            for group, bit in enumerate((1, 2, 4)):
                assert bool(status & bit) == combo[group], (combo, bad, status)
            assert not status & (1 << 7)
            if combo[0] or combo[1]:
                np.testing.assert_allclose(out, [p[0] * p[1], 0, 0, 0], rtol=1e-6)
            ref = reference(code.function, *(np.atleast_2d(a) for a in _as_seen(code, y, r, xi)), p)
            assert rel_err(out, ref[0][0]) <= TOL[code.interface.precision]
            assert int(status) == int(ref[2][0])


def test_agrees_with_the_default_build(tmp_path):
    """The specialised and the runtime-parameter double steps give the same outputs (the
    folded constants are the products the default build computes) to 1e-12."""
    require_tool("gcc")
    outs = []
    for specialise in (False, True):
        code = generate(paper_design(), check=False, specialise=specialise)
        folder = tmp_path / f"s{specialise}"
        write_code(code, folder)
        step = CompiledStep(build_shared(folder, folder / "build", cc="gcc"), code.interface)
        Y, R, XI = envelope_inputs(np.random.default_rng(14), 3000, len(code.interface.state_names))
        outs.append(step.run_batch(Y, R, XI))
    for a, b in zip(*outs, strict=True):
        assert rel_err(a, b) <= TOL["double"]


@pytest.mark.tools
def test_self_test_strict_builds_sanitizers_and_valgrind(built, tmp_path):
    """The generated C test passes with gcc and clang at -O0 and -O2 (strict flags, no
    warnings), under ASan + UBSan, and under valgrind memcheck without errors."""
    _, _, folder = built
    clang = require_tool("clang")
    for cc, opt in itertools.product(["gcc", clang], ("-O0", "-O2")):
        res = make(folder, "check", build=tmp_path / f"{Path(cc).name}{opt}", cc=cc,
                   cflags=f"{STRICT_CFLAGS} -Wshadow {opt}")
        assert "0 failures" in res.stdout
        assert "warning" not in (res.stdout + res.stderr).lower()
    valgrind = require_tool("valgrind")
    exe = tmp_path / "gcc-O2" / "vdva_test"
    proc = subprocess.run([valgrind, "--error-exitcode=3", "--leak-check=full", str(exe)],
                          capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr[-2000:]


_DRIVER = r"""
#include <stdio.h>
#include "vdva.h"
/* stdin: records of (y[12], r[12], xi[N_STATE]) as doubles; stdout: out, state, status */
int main(void) {
  double rec[24 + VDVA_N_STATE + 1];
  long n = 0;
  while (fread(rec, sizeof(double), 24 + VDVA_N_STATE, stdin) == 24 + VDVA_N_STATE) {
    vdva_state s; vdva_measurement m; vdva_setpoint r; vdva_output o;
    vdva_real *pm = (vdva_real *)(void *)&m, *pr = (vdva_real *)(void *)&r,
              *ps = (vdva_real *)(void *)&s, *po = (vdva_real *)(void *)&o;
    double w[VDVA_N_OUTPUT + VDVA_N_STATE + 1];
    int i;
    for (i = 0; i < 12; ++i) { pm[i] = (vdva_real)rec[i]; pr[i] = (vdva_real)rec[12 + i]; }
    for (i = 0; i < VDVA_N_STATE; ++i) ps[i] = (vdva_real)rec[24 + i];
    w[VDVA_N_OUTPUT + VDVA_N_STATE] = (double)vdva_step(&s, &m, &r, &o);
    for (i = 0; i < VDVA_N_OUTPUT; ++i) w[i] = (double)po[i];
    for (i = 0; i < VDVA_N_STATE; ++i) w[VDVA_N_OUTPUT + i] = (double)ps[i];
    fwrite(w, sizeof(double), VDVA_N_OUTPUT + VDVA_N_STATE + 1, stdout);
    ++n;
  }
  fprintf(stderr, "%ld records\n", n);
  return 0;
}
"""


@pytest.mark.tools
def test_sanitizers_report_nothing_on_hostile_inputs(built, tmp_path):
    """clang ASan + UBSan (float-divide-by-zero, float-cast-overflow too): envelope inputs,
    NaN/±Inf in every combination of groups, tilts of ±90° and beyond, huge values, thrust
    demand at and below zero: no report, finite outputs, the groups' flags."""
    code, _, folder = built
    clang = require_tool("clang")
    nxi = len(code.interface.state_names)
    rng = np.random.default_rng(15)
    Y, R, XI = envelope_inputs(rng, 2000, nxi)
    rows, masks = [], []
    for k in range(len(Y)):
        rows.append((Y[k], R[k], XI[k]))
        masks.append(0)
    for mask in range(1, 8):
        for bad in (np.nan, np.inf, -np.inf):
            y, r, xi = Y[mask].copy(), R[mask].copy(), XI[mask].copy()
            for g, arr in enumerate((y, r, xi)):
                if mask >> g & 1:
                    arr[rng.integers(arr.size)] = bad
            rows.append((y, r, xi))
            masks.append(mask)
    big = 1e30 if code.interface.precision == "float" else 1e300
    for y34 in (np.pi / 2, -np.pi / 2, np.pi, 1e3, big):
        y = np.zeros(12)
        y[3] = y[4] = y34
        rows.append((y, np.zeros(12), np.zeros(nxi)))
        masks.append(0)
    for ddz in (-9.81, -100.0, -1e6):
        r = np.zeros(12)
        r[8] = ddz
        rows.append((np.zeros(12), r, np.zeros(nxi)))
        masks.append(0)
    (tmp_path / "driver.c").write_text(_DRIVER)
    exe = tmp_path / "driver"
    flags = (f"{STRICT_CFLAGS} -O1 -g -fno-omit-frame-pointer -fsanitize=address,undefined,"
             "float-divide-by-zero,float-cast-overflow -fno-sanitize-recover=all")
    subprocess.run([clang, *flags.split(), f"-I{folder}", str(tmp_path / "driver.c"),
                    str(folder / "vdva.c"), "-lm", "-o", str(exe)], check=True, capture_output=True)
    blob = np.concatenate([np.concatenate(row) for row in rows]).astype("<f8").tobytes()
    res = subprocess.run([str(exe)], input=blob, capture_output=True, check=False)
    stderr = res.stderr.decode()
    assert res.returncode == 0 and "runtime error" not in stderr, stderr
    assert f"{len(rows)} records" in stderr
    out = np.frombuffer(res.stdout, "<f8").reshape(len(rows), -1)
    assert np.isfinite(out).all()
    status = out[:, -1].astype(np.int64)
    for k, mask in enumerate(masks):
        for g, bit in enumerate((1, 2, 4)):
            assert bool(status[k] & bit) == bool(mask >> g & 1), (k, mask, status[k])


@pytest.mark.tools
def test_float_build_has_no_double_arithmetic_on_the_cortex_m4f(tmp_path):
    """The float object links no double helpers (no __aeabi_d*); its step is smaller than
    the runtime-parameter step's; its frame is under the 256-byte budget."""
    cc = require_tool("arm-none-eabi-gcc")
    nm = require_tool("arm-none-eabi-nm")
    texts = {}
    for specialise in (False, True):
        code = generate(paper_design(), precision="float", rotors=False, check=False,
                        specialise=specialise)
        folder = tmp_path / f"s{specialise}"
        write_code(code, folder)
        obj = folder / "vdva.o"
        subprocess.run([cc, *ARM_CFLAGS, "-std=c99", "-Wall", "-Wextra", "-Werror", "-Wdouble-promotion",
                        "-c", str(folder / "vdva.c"), "-o", str(obj)], check=True)
        symbols = subprocess.run([nm, str(obj)], check=True, capture_output=True, text=True).stdout
        assert "__aeabi_d" not in symbols
        m = measure(folder, arm_folder=folder)
        texts[specialise] = m.arm_text_step
        assert m.arm_stack_step <= 256
    assert texts[True] < texts[False]


@pytest.mark.tools
def test_firmware_under_qemu_matches_the_host_build(tmp_path):
    """The specialised float wrench-only step on the emulated Cortex-M4F: step by step within
    PIL_RTOL of full scale, status words identical; its emulated count below the default's."""
    require_tool("arm-none-eabi-gcc")
    require_tool("qemu-system-arm")
    design = paper_design()
    vectors = record_pil_vectors(design)
    counts = {}
    for specialise in (True, False):
        code = generate(design, precision="float", rotors=False, check=False, specialise=specialise)
        folder = tmp_path / f"gen{specialise}"
        write_code(code, folder)
        write_firmware(folder, code, vectors)
        result = run_pil(folder)
        counts[specialise] = result.instructions_per_step
        if specialise:
            step_by_step = compare_outputs(result, host_outputs(folder, code.interface, vectors,
                                                                states=result.states),
                                           output_full_scale(code.design)[:4])
            assert step_by_step.passed and step_by_step.status_mismatches == 0, step_by_step
            assert step_by_step.max_rel_error <= PIL_RTOL
    assert 0 < counts[True] < counts[False]


def test_cli_writes_the_specialised_step(tmp_path):
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["codegen", "--specialise", "--no-rotor-forces", "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert "parameters compiled in" in res.output
    assert "vdva_step(vdva_state *state" in (out / "vdva.h").read_text()


@pytest.mark.tools
def test_cli_specialised_firmware_folder_builds(tmp_path):
    """--specialise --target cortex-m4f: the harness calls the four-argument step and builds."""
    cc = require_tool("arm-none-eabi-gcc")
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["codegen", "--specialise", "--target", "cortex-m4f", "--out", str(out)])
    assert res.exit_code == 0, res.output
    main_c = (out / "firmware" / "main.c").read_text()
    assert "vdva_params" not in main_c and "fn(state, &records[k].meas" in main_c
    make(out / "firmware", "firmware", cc=cc)
    assert (out / "firmware" / "build" / "vdva_firmware.elf").stat().st_size > 0
