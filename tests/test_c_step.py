"""The lean C step (issue 12): the law updates the state in place only when that is safe, the
buffered variant agrees with the reference as well, and what the step no longer does.

The equivalence of the generated step as committed is tested in ``test_codegen.py``; here the
other branch of :func:`vdva_design.codegen.c_step.step_definition` (a buffer for the next
state) is built and compared too, so neither variant is untested.
"""

from __future__ import annotations

import numpy as np
import pytest
from codegen_support import TOL, envelope_inputs, reference, rel_err, require_tool

from vdva_design.codegen import generate as generate_module
from vdva_design.codegen.casadi_c import updates_in_place
from vdva_design.codegen.ctypes_step import CompiledStep, build_shared
from vdva_design.codegen.generate import generate, write_code
from vdva_design.design import paper_design

SAFE = """static int casadi_f0(const casadi_real** arg, casadi_real** res, int mem) {
  a0=arg[2][0];
  a1=arg[2][1];
  res[1][0]=a1;
  res[1][1]=a0;
}
"""


def test_in_place_needs_every_read_before_its_write():
    assert updates_in_place(SAFE, 0, arg=2, res=1)
    late = SAFE.replace("  a1=arg[2][1];\n  res[1][0]=a1;\n", "  res[1][0]=a0;\n  a1=arg[2][0];\n")
    assert not updates_in_place(late, 0, arg=2, res=1)          # entry 0 written, then read
    twice = SAFE.replace("  a1=arg[2][1];", "  a1=arg[2][0];")
    assert not updates_in_place(twice, 0, arg=2, res=1)         # entry 0 read twice
    other = SAFE.replace("arg[2]", "arg[1]")                     # another input: no conflict
    assert updates_in_place(other, 0, arg=2, res=1)


def test_paper_step_updates_its_state_in_place_without_libm_min_max():
    code = generate(paper_design(), check=False)
    c = code.files["vdva.c"]
    assert "res[1] = (vdva_real *)(void *)state;" in c and "vdva_real xi_next[" not in c
    assert "fmin(x, y)" not in c and "fmax(x, y)" not in c       # comparisons, not calls
    assert code.step_operations < code.function.n_instructions() / 2


@pytest.mark.parametrize("precision", ["double", "float"])
def test_buffered_next_state_agrees_too(tmp_path, monkeypatch, precision):
    """With the in-place update refused, the buffered step is the reference's step as well."""
    require_tool("gcc")
    monkeypatch.setattr(generate_module, "updates_in_place", lambda *a, **k: False)
    code = generate(paper_design(), precision=precision, check=False)
    assert "vdva_real xi_next[16]" in code.files["vdva.c"]
    write_code(code, tmp_path)
    step = CompiledStep(build_shared(tmp_path, tmp_path / "build", cc="gcc"), code.interface)
    dtype = np.float32 if precision == "float" else np.float64
    Y, R, XI = (a.astype(dtype).astype(np.float64) for a in
                envelope_inputs(np.random.default_rng(9), 2_000, len(code.interface.state_names)))
    out, xi_next, status, _ = step.run_batch(Y, R, XI)
    ref = reference(code.function, Y, R, XI, step.default_params.astype(np.float64))
    assert max(rel_err(out, ref[0]), rel_err(xi_next, ref[1])) <= TOL[precision]
    assert np.count_nonzero(status != ref[2]) <= (0 if precision == "double" else 2)
