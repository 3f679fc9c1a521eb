"""The generated C step with the rotor speed input (issue 13): equivalence, NaN/Inf, the interface."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from codegen_support import TOL, envelope_inputs, rel_err, require_tool

from vdva_design.codegen.ctypes_step import CompiledStep, build_shared, make
from vdva_design.codegen.generate import generate, write_code
from vdva_design.design import AXES, paper_design
from vdva_design.model.rotors import embedded_parameters
from vdva_design.model.status_word import ADAPTIVE_STATUS_BIT

#: Nominal rotor speed of the test design, rad/s (harmonics Ω / W0).
W0 = 5.0
N = 10_000


def _design():
    """The paper's design, every absorber rotor-driven over ±30 %; x, θ with constant k_a."""
    d = paper_design()
    return d.with_axes({a: replace(d.axes[a], absorbers=tuple(
        replace(ab, source="rotor", harmonic=ab.omega / W0, omega_min=0.7 * ab.omega,
                omega_max=1.3 * ab.omega,
                stiffness_law="constant-ka" if a in ("x", "theta") else "constant-ma")
        for ab in d.axes[a].absorbers)) for a in AXES})


def _rotor_speeds(rng, n):
    """Rotor speeds across and past the clamps (negative too), 3 % each NaN, +Inf, −Inf."""
    w = rng.uniform(-0.5, 2.0, n) * W0
    kind = rng.random(n)
    w[kind < 0.03] = np.nan
    w[(kind >= 0.03) & (kind < 0.06)] = np.inf
    w[(kind >= 0.06) & (kind < 0.09)] = -np.inf
    return w


def test_fixed_designs_keep_the_step_signature():
    code = generate(paper_design(), check=False)
    assert not code.interface.rotor_speed
    assert "rotor_speed" not in code.files["vdva.h"] and "ROTOR_SPEED" not in code.files["vdva.h"]


def test_the_header_documents_the_rotor_speed_argument():
    code = generate(_design(), check=False)
    h = code.files["vdva.h"]
    assert code.interface.rotor_speed
    assert "const vdva_setpoint *setp, vdva_real rotor_speed, vdva_output *out);" in h
    assert f"#define VDVA_STATUS_ROTOR_SPEED_NONFINITE (1u << {ADAPTIVE_STATUS_BIT})" in h
    assert "the measured mean rotor speed, rad/s" in h
    assert "vdva_real harmonic_x_0;" in h and "vdva_real chi_x_0;" in h and "vdva_real period;" in h
    assert "#define VDVA_NOMINAL_ROTOR_SPEED 5.0" in h
    spec = generate(_design(), check=False, specialise=True).files["vdva.h"]
    assert "uint32_t vdva_step(vdva_state *state," in spec
    assert "vdva_real rotor_speed, vdva_output *out);" in spec


@pytest.mark.parametrize(("precision", "specialise", "n"), [
    ("double", False, N), ("float", False, N), ("double", True, N),
    pytest.param("double", False, 100_000, marks=pytest.mark.slow),     # issue 13: 1e5 inputs
    pytest.param("float", False, 100_000, marks=pytest.mark.slow)])
def test_c_step_matches_the_python_step_with_the_rotor_speed(tmp_path, precision, specialise, n):
    """``n`` seeded envelope inputs with rotor speeds across and past the clamps, NaN and ±Inf:
    the C step within TOL of the Python step, the same status word (float: a flag may flip at
    a threshold), the rotor-speed bit exactly on the non-finite speeds, outputs finite."""
    require_tool("gcc")
    code = generate(_design(), precision=precision, check=False, specialise=specialise)
    write_code(code, tmp_path)
    assert make(tmp_path, "check").stdout.strip().endswith(", 0 failures")   # its own cases
    step = CompiledStep(build_shared(tmp_path, tmp_path / "build", cc="gcc"), code.interface)
    rng = np.random.default_rng(1313)
    dtype = np.float32 if precision == "float" else np.float64
    Y, R, XI = envelope_inputs(rng, n, len(code.interface.state_names))
    W = _rotor_speeds(rng, n)
    Y, R, XI, W = (a.astype(dtype).astype(np.float64) for a in (Y, R, XI, W))
    out, xi_next, status, forces = step.run_batch(Y, R, XI, W=W)
    p = embedded_parameters(code.design) if specialise else step.default_params.astype(np.float64)
    res = code.function.map(n)(Y.T, R.T, XI.T, np.tile(p[:, None], (1, n)), W[None, :])
    ref = [np.array(a).T for a in res]
    assert max(rel_err(out, ref[0]), rel_err(xi_next, ref[1].reshape(n, -1))) <= TOL[precision]
    ref_status = ref[2].ravel().astype(np.int64)
    assert np.count_nonzero(status != ref_status) <= (0 if precision == "double" else n // 1000)
    bad = ~np.isfinite(W)
    assert np.all(status[bad] >> ADAPTIVE_STATUS_BIT & 1)
    assert not np.any(status[~bad] >> ADAPTIVE_STATUS_BIT & 1)
    assert np.all(np.isfinite(out)) and np.all(np.isfinite(xi_next)) and np.all(np.isfinite(forces))


def test_a_nan_rotor_speed_is_the_nominal_step_in_c(tmp_path):
    require_tool("gcc")
    code = generate(_design(), check=False)
    write_code(code, tmp_path)
    step = CompiledStep(build_shared(tmp_path, tmp_path / "build", cc="gcc"), code.interface)
    y = np.zeros(12)
    y[0] = 0.05
    xi = np.full(len(code.interface.state_names), 0.01)
    nominal = step(y, np.zeros(12), xi, rotor_speed=np.nan)
    for w in (np.inf, -np.inf):
        again = step(y, np.zeros(12), xi, rotor_speed=w)
        assert np.array_equal(again[0], nominal[0]) and np.array_equal(again[1], nominal[1])
        assert again[2] == nominal[2] and nominal[2] >> ADAPTIVE_STATUS_BIT & 1
    with pytest.raises(ValueError, match="rotor_speed"):
        step(y, np.zeros(12), xi)
