"""Generated C under the tools a flight-code review uses: sanitizers, the Cortex-M4F
cross compiler, CMake, and the compiled C controller in the closed loop (``simulate``'s
mode ``"c"`` against mode ``"sampled"``).

These need clang, arm-none-eabi-gcc (with newlib), cmake: without them they skip,
or fail when ``CI`` is set.
"""

from __future__ import annotations

import math
import re
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from codegen_support import envelope_inputs, require_tool

from vdva_design.codegen.ctypes_step import STRICT_CFLAGS, make
from vdva_design.codegen.generate import generate, write_code
from vdva_design.design import paper_design
from vdva_design.model.rotors import embedded_parameters
from vdva_design.scenarios.parse import get_scenario
from vdva_design.sim.simulate import scenario_design, simulate

pytestmark = [pytest.mark.slow, pytest.mark.tools]

DRIVER = Path(__file__).parent / "c" / "step_driver.c"
ARM_FLAGS = "-mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard -Os"


def _generated(tmp_path, precision):
    code = generate(paper_design(), precision=precision, check=False)
    folder = tmp_path / f"gen-{precision}"
    write_code(code, folder)
    return code, folder


# --------------------------------------------------------------------------- sanitizers

def _hostile_records(code, rng):
    """Inputs for the sanitizers: envelope, NaN/±Inf per group and in every combination,
    ±90° (and beyond) tilt, zero and negative thrust demand, extreme finite values."""
    nxi = len(code.interface.state_names)
    p0 = embedded_parameters(code.design)
    rows = []

    def add(y, r, xi, p=p0, kind=""):
        rows.append((np.asarray(y, float), np.asarray(r, float), np.asarray(xi, float),
                     np.asarray(p, float), kind))

    Y, R, XI = envelope_inputs(rng, 3000, nxi)
    for k in range(len(Y)):
        add(Y[k], R[k], XI[k])
    big = 1e30 if code.interface.precision == "float" else 1e300
    for mask in range(1, 16):
        for bad in (np.nan, np.inf, -np.inf):
            y, r, xi, p = Y[mask].copy(), R[mask].copy(), XI[mask].copy(), p0.copy()
            for g, arr in enumerate((y, r, xi, p)):
                if mask >> g & 1:          # p: a step parameter (the rotor ones set bit 10)
                    arr[rng.integers(arr.size - (3 if g == 3 else 0))] = bad
            add(y, r, xi, p, kind=f"nan{mask}")
    for tilt in (math.pi / 2, -math.pi / 2, math.pi, -math.pi, 1e3):
        for i in (3, 4):
            y = np.zeros(12)
            y[i] = tilt
            add(y, np.zeros(12), np.zeros(nxi))
        y = np.zeros(12)
        y[3] = y[4] = tilt
        add(y, np.zeros(12), np.zeros(nxi))
    for ddz in (-9.81, -9.81 * 0.9, -100.0, -1e6):          # thrust demand zero or below
        r = np.zeros(12)
        r[8] = ddz
        add(np.zeros(12), r, np.zeros(nxi))
    for scale in (big, -big):
        add(np.full(12, scale), np.full(12, -scale), np.full(nxi, scale))
    return rows


def _run_driver(exe, rows, code):
    nxi = len(code.interface.state_names)
    blob = np.concatenate([np.concatenate([y, r, xi, p]) for y, r, xi, p, _ in rows]).astype("<f8")
    res = subprocess.run([str(exe)], input=blob.tobytes(), capture_output=True, check=False)
    width = code.interface.n_output + nxi + 1
    out = np.frombuffer(res.stdout, dtype="<f8").reshape(-1, width)
    return res, out


@pytest.mark.parametrize("cc,precision", [("clang", "double"), ("clang", "float"), ("gcc", "double")])
def test_sanitizers_report_nothing(tmp_path, cc, precision):
    """ASan + UBSan (float-divide-by-zero, float-cast-overflow too) over hostile inputs:
    no report; outputs finite; non-finite input groups flagged."""
    cc = require_tool(cc)
    code, folder = _generated(tmp_path, precision)
    exe = tmp_path / "driver"
    flags = (f"{STRICT_CFLAGS} -O1 -g -fno-omit-frame-pointer -fsanitize=address,undefined,"
             "float-divide-by-zero,float-cast-overflow -fno-sanitize-recover=all")
    subprocess.run([cc, *flags.split(), f"-I{folder}", str(DRIVER), str(folder / "vdva.c"), "-lm",
                    "-o", str(exe)], check=True, capture_output=True, text=True)
    rows = _hostile_records(code, np.random.default_rng(11))
    res, out = _run_driver(exe, rows, code)
    stderr = res.stderr.decode()
    assert res.returncode == 0, stderr
    assert "runtime error" not in stderr and "AddressSanitizer" not in stderr, stderr
    assert f"{len(rows)} records" in stderr
    n_out = code.interface.n_output
    assert np.isfinite(out[:, :n_out]).all()
    status = out[:, -1].astype(np.int64)
    for k, (*_, kind) in enumerate(rows):
        if kind.startswith("nan"):
            mask = int(kind[3:])
            for g, bit in enumerate((1, 2, 4, 128)):
                assert bool(status[k] & bit) == bool(mask >> g & 1), (kind, status[k])
            assert np.isfinite(out[k]).all()


# --------------------------------------------------------------------------- Cortex-M4F

def test_cortex_m4f_build_without_warnings(tmp_path):
    """arm-none-eabi-gcc, float: strict flags + -Wdouble-promotion, no warning, no software
    double (no __aeabi_d*), no heap, bounded static stack; it links against newlib's libm."""
    cc = require_tool("arm-none-eabi-gcc")
    nm = require_tool("arm-none-eabi-nm")
    _, folder = _generated(tmp_path, "float")
    build = tmp_path / "arm"
    flags = (f"{STRICT_CFLAGS} {ARM_FLAGS} -Wdouble-promotion -ffunction-sections -fdata-sections "
             "-fstack-usage")
    res = make(folder, "lib", build=build, cc=cc, cflags=flags, AR="arm-none-eabi-ar")
    assert "warning" not in (res.stdout + res.stderr).lower()
    syms = subprocess.run([nm, str(build / "libvdva.a")], check=True, capture_output=True,
                          text=True).stdout
    undefined = {line.split()[-1] for line in syms.splitlines() if " U " in line}
    # <math.h> only, and memcpy/memset that GCC may emit for struct assignment
    # (atan2f, sqrtf, sinf, tanf: the attitude conversion, vdva_measurement_from_quaternion)
    assert undefined <= {"atanf", "atan2f", "cosf", "fmaxf", "fminf", "fabsf", "sinf", "sqrtf",
                         "tanf", "sincosf", "memcpy", "memset"}, undefined
    su = (build / "vdva.su").read_text()
    step_line = next(line for line in su.splitlines() if ":vdva_step\t" in line)
    stack = int(step_line.split("\t")[1])
    assert "static" in step_line and stack < 2048, step_line
    main = tmp_path / "main.c"
    main.write_text('#include "vdva.h"\nint main(void) {\n  vdva_params p; vdva_state s;\n'
                    '  vdva_measurement m = {0}; vdva_setpoint r = {0}; vdva_output o;\n'
                    '  const vdva_real q[4] = {1.0f, 0.0f, 0.0f, 0.0f}, w[3] = {0.0f, 0.0f, 0.0f};\n'
                    '  vdva_init(&p, &s);\n  vdva_measurement_set_attitude(&m, q, w);\n'
                    '  return (int)vdva_step(&p, &s, &m, &r, &o);\n}\n')
    subprocess.run([cc, *STRICT_CFLAGS.split(), *ARM_FLAGS.split(), "--specs=nosys.specs",
                    "-Wl,--gc-sections", f"-I{folder}", str(main), str(build / "libvdva.a"), "-lm",
                    "-o", str(tmp_path / "fw.elf")], check=True, capture_output=True, text=True)
    # the double build compiles cleanly too (software double on this FPU: not recommended)
    _, folder_d = _generated(tmp_path, "double")
    res = make(folder_d, "lib", build=tmp_path / "arm-d", cc=cc, cflags=f"{STRICT_CFLAGS} {ARM_FLAGS}",
               AR="arm-none-eabi-ar")
    assert "warning" not in (res.stdout + res.stderr).lower()


def test_cmake_builds_and_ctest_passes(tmp_path):
    cmake = require_tool("cmake")
    ctest = require_tool("ctest", ci=False)
    _, folder = _generated(tmp_path, "double")
    build = tmp_path / "cmake-build"
    subprocess.run([cmake, "-S", str(folder), "-B", str(build), f"-DCMAKE_C_FLAGS={STRICT_CFLAGS}"],
                   check=True, capture_output=True, text=True)
    subprocess.run([cmake, "--build", str(build)], check=True, capture_output=True, text=True)
    res = subprocess.run([ctest, "--test-dir", str(build), "--output-on-failure"],
                         capture_output=True, text=True, check=False)
    assert res.returncode == 0, res.stdout + res.stderr


# --------------------------------------------------------------------------- in the loop

@pytest.fixture(scope="module")
def disturbed_hover():
    scenario = get_scenario("paper-1-disturbed")
    design = scenario_design(scenario)
    sampled = simulate(design, scenario, mode="sampled")
    pd = simulate(design.without_absorbers(), scenario, mode="sampled")
    return scenario, design, sampled, pd


def _late_errors(result):
    late = result.t > 30.0
    return [np.abs(result.error(a)[late]).max() for a in ("x", "y", "z")]


def _with_precision(design, precision):
    return replace(design, controller=replace(design.controller, precision=precision))


def test_compiled_c_in_the_loop_equals_sampled_mode(disturbed_hover):
    """``simulate(..., "c")``: the paper's disturbed hover with the generated C step (double,
    compiled, ctypes) in the loop equals sampled mode to ≤ 1e-9 in every recorded signal
    (4e-12 measured), status words included, and rejects the disturbances as it does."""
    require_tool("gcc")
    scenario, design, sampled, pd = disturbed_hover
    c = simulate(_with_precision(design, "double"), scenario, mode="c")
    assert c.mode == "c" and c.library is not None and c.state.shape == sampled.state.shape
    for name in ("state", "controller_state", "inputs", "reference", "pose_ref", "attitude_star",
                 "virtual_control", "disturbance"):
        assert np.max(np.abs(getattr(c, name) - getattr(sampled, name))) <= 1e-9, name
    np.testing.assert_array_equal(c.status, sampled.status)
    # rejection: after the disturbances start (t > 20 s) the late errors are those of the
    # sampled mode and far below the PD baseline's (absorbers removed)
    for axis, err_c, err_s, err_pd in zip(("x", "y", "z"), _late_errors(c), _late_errors(sampled),
                                          _late_errors(pd), strict=True):
        assert err_c == pytest.approx(err_s, abs=1e-9)
        assert err_c < 0.1 * err_pd, axis


def test_float_c_in_the_loop_flies_the_same_hover(disturbed_hover):
    """The float build in the same loop stays within 0.1 mm / 0.1 mrad of the double sampled
    mode (6e-6 measured) and rejects the disturbances as well."""
    require_tool("gcc")
    scenario, design, sampled, pd = disturbed_hover
    c = simulate(_with_precision(design, "float"), scenario, mode="c")
    assert np.max(np.abs(c.pose - sampled.pose)) <= 1e-4
    for err_c, err_s, err_pd in zip(_late_errors(c), _late_errors(sampled), _late_errors(pd),
                                    strict=True):
        assert abs(err_c - err_s) <= 1e-4 and err_c < 0.1 * err_pd


# --------------------------------------------------------------------------- benchmark

def test_benchmark_script_runs_and_hand_step_agrees():
    """benchmarks/bench_codegen.py prints the side-by-side table; its hand-written step is
    the same step (so the comparison is fair)."""
    for tool in ("gcc", "valgrind", "callgrind_annotate", "arm-none-eabi-gcc"):
        require_tool(tool)
    script = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_codegen.py"
    res = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, check=False)
    assert res.returncode == 0, res.stderr
    err = float(res.stdout.split("max rel. error ")[1].split(",")[0])
    assert err <= 1e-12 and "status mismatches 0 /" in res.stdout
    for label in ("Cortex-M4F object .text", "stack of the step function", "host instructions per step"):
        assert label in res.stdout


# --------------------------------------------------------------------------- valgrind memcheck

@pytest.mark.parametrize("precision", ["double", "float"])
def test_memcheck_clean(tmp_path, precision):
    """valgrind memcheck on the generated C test: no invalid access, no uninitialised value
    used; the one heap block is stdio's buffer for printf (the step never allocates)."""
    valgrind = require_tool("valgrind")
    _, folder = _generated(tmp_path, precision)
    build = tmp_path / "b"
    make(folder, "all", build=build, cc="gcc", cflags=f"{STRICT_CFLAGS} -O0 -g")
    res = subprocess.run([valgrind, "--error-exitcode=3", "--track-origins=yes", str(build / "vdva_test")],
                         capture_output=True, text=True, check=False)
    assert res.returncode == 0, res.stderr
    assert "ERROR SUMMARY: 0 errors" in res.stderr
    assert re.search(r"total heap usage: [01] allocs", res.stderr), res.stderr
    assert re.search(r"vdva_test: [1-9]\d* checks, 0 failures", res.stdout), res.stdout
