"""The generated C equals the CasADi reference step, builds strictly, and is clean at link level.

Relative error is measured element by element as |c − ref| / max(1, |ref|), where
``ref`` is the CasADi step (double) evaluated on the very inputs the C sees (rounded
to float first for the float build): ≤ 1e-12 in double, ≤ 1e-4 in float.
"""

from __future__ import annotations

import itertools
import re
import shutil
import subprocess
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from codegen_support import TOL, envelope_inputs, force_scale, reference, rel_err, require_tool

from vdva_design.cli import main
from vdva_design.codegen.ctypes_step import STRICT_CFLAGS, CompiledStep, build_shared, make
from vdva_design.codegen.generate import DesignRejected, generate, write_code
from vdva_design.design import AxisLoop, paper_design
from vdva_design.model.rotors import embedded_parameters

ROOT = Path(__file__).resolve().parents[1]
N_RANDOM = 100_000
#: The <math.h> functions the generated C may call: the step's, and atan2, sqrt, tan of the
#: attitude conversion (<prefix>_measurement_from_quaternion).
MATH_FUNCTIONS = ("atan", "atan2", "cos", "fmax", "fmin", "fabs", "sin", "sqrt", "tan")


@pytest.fixture(scope="module", params=["double", "float"])
def built(request, tmp_path_factory):
    """(code, compiled step) of the paper's design in one precision, gcc -O2 strict."""
    require_tool("gcc")
    code = generate(paper_design(), precision=request.param, check=False)
    folder = tmp_path_factory.mktemp(f"gen-{request.param}")
    write_code(code, folder)
    lib = build_shared(folder, folder / "build", cc="gcc")
    return code, CompiledStep(lib, code.interface), folder


def _as_seen(code, *arrays):
    """The inputs as the C sees them: rounded to the C real type, back in float64."""
    dtype = np.float32 if code.interface.precision == "float" else np.float64
    return [np.asarray(a).astype(dtype).astype(np.float64) for a in arrays]


@pytest.mark.parametrize("n", [10_000, pytest.param(N_RANDOM, marks=pytest.mark.slow)])
def test_equivalence_random_envelope(built, n):
    """100,000 (10,000 when not slow) seeded envelope inputs: C step = CasADi step within
    TOL, none non-finite, the same status word."""
    code, step, _ = built
    nxi = len(code.interface.state_names)
    Y, R, XI = envelope_inputs(np.random.default_rng(5), n, nxi)
    Y, R, XI = _as_seen(code, Y, R, XI)
    p = step.default_params.astype(np.float64)
    out, xi_next, status, forces = step.run_batch(Y, R, XI)
    ref = reference(code.function, Y, R, XI, p)
    tol = TOL[code.interface.precision]
    errors = {"out": rel_err(out, ref[0]), "xi_next": rel_err(xi_next, ref[1]),
              "forces": rel_err(forces, ref[3], force_scale(ref[0], p[-3], p[-2]))}
    assert all(np.isfinite(a).all() for a in (out, xi_next, forces))
    assert max(errors.values()) <= tol, errors
    mismatched = np.count_nonzero(status != ref[2])
    if code.interface.precision == "double":
        assert mismatched == 0
    else:   # a float comparison may flip at a saturation or tilt threshold: the output is
        assert mismatched <= n // 1000      # continuous there, only the flag differs
    # the envelope visits the guards, not only the nominal law
    for bit in (3, 4, 5, 6, 8, 9):
        assert np.count_nonzero(ref[2] & (1 << bit)) > n // 100, bit
    assert np.count_nonzero(ref[2] == 0) > n // 100


def test_nan_in_every_combination_of_input_groups(built):
    """Every non-empty combination of NaN/±Inf in (y, r, xi, p): finite outputs, flags set."""
    code, step, _ = built
    nxi = len(code.interface.state_names)
    rng = np.random.default_rng(7)
    p0 = step.default_params.astype(np.float64)
    flags = {0: 1, 1: 2, 2: 4, 3: 128}
    for combo in itertools.product([False, True], repeat=4):
        if not any(combo):
            continue
        for bad in (np.nan, np.inf, -np.inf):
            y, r, xi = (a[0] for a in envelope_inputs(rng, 1, nxi))
            p = p0.copy()
            for group, arr in enumerate((y, r, xi, p)):
                if combo[group]:
                    arr[rng.integers(arr.size - (3 if group == 3 else 0))] = bad  # rotor p: bit 10
            out, xi_next, status, forces = step(y, r, xi, p)
            assert np.isfinite(out).all() and np.isfinite(xi_next).all() and np.isfinite(forces).all()
            for group, bit in flags.items():
                assert bool(status & bit) == combo[group], (combo, bad, status)
            if combo[0] or combo[1] or combo[3]:      # safe output: hover thrust, no torque
                np.testing.assert_allclose(out, [p0[0] * p0[1], 0, 0, 0], rtol=1e-6)
            ref = reference(code.function, *(np.atleast_2d(a) for a in _as_seen(code, y, r, xi)),
                            p if combo[3] else p0)
            assert rel_err(out, ref[0][0]) <= TOL[code.interface.precision]


@pytest.mark.tools
def test_c_self_test_and_strict_builds(built, tmp_path):
    """The generated C test passes; gcc and clang, -O0 and -O2, strict flags, no warnings."""
    _, _, folder = built
    compilers = ["gcc", require_tool("clang")]
    for cc, opt in itertools.product(compilers, ("-O0", "-O2")):
        res = make(folder, "check", build=tmp_path / f"{Path(cc).name}{opt}", cc=cc,
                   cflags=f"{STRICT_CFLAGS} {opt}")
        assert "0 failures" in res.stdout
        assert "warning" not in (res.stdout + res.stderr).lower()


def test_nm_no_heap_and_every_global_prefixed(built, tmp_path):
    """`nm`: no malloc/calloc/realloc/free; every defined global starts with the prefix;
    only <math.h> functions are needed."""
    code, _, folder = built
    nm = require_tool("nm")
    make(folder, "lib", build=tmp_path, cc="gcc", cflags=f"{STRICT_CFLAGS} -O2")
    lines = subprocess.run([nm, str(tmp_path / "libvdva.a")], check=True, capture_output=True,
                           text=True).stdout.splitlines()
    syms = [line.split()[-2:] for line in lines if re.match(r"^\s*[0-9a-f]*\s+[A-Za-z]\s", line)]
    defined = {name for kind, name in syms if kind in "TDRBCGS"}
    undefined = {name for kind, name in syms if kind == "U"}
    assert defined == {"vdva_init", "vdva_step", "vdva_measurement_from_quaternion",
                       "vdva_measurement_set_attitude"}
    assert not undefined & {"malloc", "calloc", "realloc", "free"}
    suffix = "f" if code.interface.precision == "float" else ""
    # a compiler may call memcpy, memset for struct copies; gcc -O2 fuses sin(a), cos(a) of
    # the conversion's ψ into sincos where the C library has it (glibc)
    assert undefined <= {f + suffix for f in (*MATH_FUNCTIONS, "sincos")} | {"memcpy", "memset"}


def test_generation_is_deterministic_and_path_free(tmp_path):
    """Two generations are byte-identical and name no path, date or time."""
    a = generate(paper_design(), check=False, precision="float", prefix="quad")
    b = generate(paper_design(), check=False, precision="float", prefix="quad")
    assert a.files == b.files
    text = "".join(a.files.values())
    assert str(Path.home()) not in text and "/tmp" not in text and str(ROOT) not in text
    assert not re.search(r"20\d\d-\d\d-\d\d|\d\d:\d\d:\d\d", text)
    assert set(a.files) >= {"quad.h", "quad.c", "quad_test.c", "Makefile", "CMakeLists.txt"}


def test_committed_codegen_is_current():
    """codegen/ holds exactly what `vdva codegen --out codegen` writes now."""
    code = generate(paper_design())
    for name, text in code.files.items():
        assert (ROOT / "codegen" / name).read_text(encoding="utf-8") == text, name


def test_other_absorber_counts_build_and_agree(tmp_path):
    """PD baseline (no state, no filter), two absorbers on x: strict build, equal to CasADi."""
    require_tool("gcc")
    base = paper_design()
    x2 = replace(base.axes["x"], absorbers=(*base.axes["x"].absorbers,
                                            replace(base.axes["x"].absorbers[0], omega=8.0)))
    pd = base.without_absorbers()
    pd = replace(pd, controller=replace(pd.controller, attitude_reference="none"))
    for k, design in enumerate((pd, base.with_axes({**base.axes, "x": x2}))):
        code = generate(design, check=False, rotors=bool(k))
        folder = tmp_path / f"d{k}"
        write_code(code, folder)
        assert "0 failures" in make(folder, "check", build=folder / "b", cc="gcc").stdout
        step = CompiledStep(build_shared(folder, folder / "b", cc="gcc"), code.interface)
        nxi = len(code.interface.state_names)
        Y, R, XI = envelope_inputs(np.random.default_rng(k), 2000, nxi)
        got = step.run_batch(Y, R, XI)
        ref = reference(code.function, Y, R, XI, step.default_params)
        for g, w in zip(got, ref, strict=True):
            assert rel_err(g, w) <= TOL["double"]


def test_rotor_forces_are_clipped(tmp_path):
    """With a per-rotor limit the C forces stay in [0, F_max] and the clip bit is set."""
    require_tool("gcc")
    d = paper_design()
    d = replace(d, vehicle=replace(d.vehicle, max_rotor_force=3.0))
    code = generate(d, check=False)
    write_code(code, tmp_path)
    step = CompiledStep(build_shared(tmp_path, tmp_path / "b", cc="gcc"), code.interface)
    Y, R, XI = envelope_inputs(np.random.default_rng(3), 3000, 16)
    out, _, status, forces = step.run_batch(Y, R, XI)
    assert forces.min() >= 0.0 and forces.max() <= 3.0
    clipped = (status & (1 << 9)) != 0
    assert 0 < clipped.sum() < len(Y)
    raw = np.linalg.solve(np.array([[1, 1, 1, 1], [0, .25, 0, -.25], [-.25, 0, .25, 0],
                                    [-.016, .016, -.016, .016]]), out[~clipped].T).T
    np.testing.assert_allclose(forces[~clipped], raw, rtol=1e-9, atol=1e-9)
    bad = embedded_parameters(d)
    bad[-3] = 0.0                                  # arm length 0: design values, flagged
    _, _, s, f = step(Y[0], R[0], XI[0], bad)
    assert s & (1 << 10) and np.isfinite(f).all()


# --------------------------------------------------------------------------- CLI

def test_cli_writes_float_with_prefix(tmp_path):
    res = CliRunner().invoke(main, ["codegen", "--precision", "float", "--prefix", "quad",
                                    "--out", str(tmp_path / "out")])
    assert res.exit_code == 0, res.output
    h = (tmp_path / "out" / "quad.h").read_text()
    assert "typedef float quad_real;" in h and "#define QUAD_FORCED 0" in h


@pytest.mark.parametrize("args", [["--prefix", "9bad"], ["--prefix", "int"], ["--rate", "10"],
                                  ["--rate", "-1"], ["no-such-config.toml"]])
def test_cli_bad_input_exit_2_nothing_written(tmp_path, args):
    res = CliRunner().invoke(main, ["codegen", *args, "--out", str(tmp_path / "out")])
    assert res.exit_code == 2, res.output
    assert not (tmp_path / "out").exists()


def _unstable_config(tmp_path) -> Path:
    cfg = tmp_path / "unstable.toml"
    cfg.write_text("[axes.phi]\nbeta0 = 1e6\nbeta1 = 100.0\n"
                   "absorbers = [{omega = 100.0, mass = 0.006225}]\n")
    return cfg


def test_cli_refuses_unstable_design_exit_1(tmp_path):
    cfg = _unstable_config(tmp_path)
    res = CliRunner().invoke(main, ["codegen", str(cfg), "--out", str(tmp_path / "out")])
    assert res.exit_code == 1, res.output
    assert "fails its checks" in res.output and "phi: sampled loop unstable" in res.output
    assert not (tmp_path / "out").exists()
    res = CliRunner().invoke(main, ["codegen", str(cfg), "--force", "--out", str(tmp_path / "out")])
    assert res.exit_code == 0, res.output
    h = (tmp_path / "out" / "vdva.h").read_text()
    assert "#define VDVA_FORCED 1" in h and "FORCED: this design FAILS its checks" in h


def test_library_refusal_names_the_failure(tmp_path):
    d = paper_design()
    d = d.with_axes({**d.axes, "x": AxisLoop(25.0, 0.01, d.axes["x"].absorbers)})
    with pytest.raises(DesignRejected, match="x"):
        generate(d)


def test_no_recursion_and_static_stack(built, tmp_path):
    """gcc's call graph (-fcallgraph-info, -O0 so nothing is inlined) is acyclic, every frame
    is static (no VLA, no alloca), and the only external calls are <math.h> functions."""
    code, _, folder = built
    obj = tmp_path / "vdva.o"
    subprocess.run(["gcc", *STRICT_CFLAGS.split(), "-O0", "-fcallgraph-info=su", "-c",
                    str(folder / "vdva.c"), "-o", str(obj)], check=True, cwd=tmp_path)
    graph = (tmp_path / "vdva.ci").read_text()
    nodes = dict(re.findall(r'node: \{ title: "([^"]+)" label: "[^"]*?\\n([^"]*)"', graph))
    edges = set(re.findall(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"', graph))
    defined = {n for n, label in nodes.items() if "bytes" in label}
    assert len(defined) >= 5 and any(s == "vdva_step" and t.endswith("vdva_cg_f0") for s, t in edges)
    assert all("(static)" in nodes[n] for n in defined)
    suffix = "f" if code.interface.precision == "float" else ""
    external = {t for _, t in edges} - defined
    assert external <= {f + suffix for f in MATH_FUNCTIONS}
    calls = {n: {t for s, t in edges if s == n and t in defined} for n in defined}
    seen, done = set(), set()

    def visit(n):                  # depth-first search: a back edge is recursion
        assert n not in seen - done, f"recursion through {n}"
        if n in done:
            return
        seen.add(n)
        for m in calls[n]:
            visit(m)
        done.add(n)

    for n in defined:
        visit(n)


def test_committed_folder_builds_with_its_own_makefile(tmp_path):
    """`make -C codegen-copy check`: the committed folder as a reader gets it, default flags."""
    require_tool("gcc")
    folder = tmp_path / "codegen"
    shutil.copytree(ROOT / "codegen", folder, ignore=shutil.ignore_patterns("build"))
    res = subprocess.run(["make", "-C", str(folder), "check"], capture_output=True, text=True,
                         check=True)
    assert "0 failures" in res.stdout and "-Werror" in res.stdout
