"""Embedded C for the controller step: CasADi code generation behind a small header.

The pipeline builds the function first, then writes every file in one place:

1. :func:`vdva_design.model.rotors.embedded_step` — the discrete step of
   :mod:`vdva_design.model.discrete_controller` (exact ZOH absorbers, command filter, tilt limit
   before 1/(cos φ cos θ), saturation, non-finite guards) plus the optional rotor
   forces of Eq. 1 — as one flat CasADi SX function, and the attitude conversion
   :func:`vdva_design.model.attitude.measurement_function` (unit quaternion and body
   rates → φ, θ, ψ, φ̇, θ̇, ψ̇) as a second one;
2. CasADi's C for it (``casadi_real`` = ``float`` or ``double``), post-processed by
   :func:`_casadi_section` so that every CasADi symbol is ``static`` and the file is
   clean at ``-std=c99 -pedantic -Wall -Wextra -Werror`` (unused parameters voided;
   in float the single-precision ``atanf``, ``cosf``, … so no double arithmetic is left);
3. the files of :func:`generate`: ``<prefix>.h`` (the stable API), ``<prefix>.c``
   (CasADi's step and the API around it), ``<prefix>_test.c`` (a C test with
   reference vectors from the CasADi step), ``Makefile``, ``CMakeLists.txt``,
   ``README.md`` and ``.gitignore``.

The output is deterministic: no time stamps, no paths; the same vdva, CasADi and
NumPy versions regenerate it byte for byte. :mod:`vdva_design.codegen.ctypes_step` builds the folder
and calls its step from Python; :mod:`vdva_design.codegen.code_metrics` measures its size, stack and
instructions per step.

Examples
--------
>>> from vdva_design.design import paper_design
>>> code = generate(paper_design(), check=False)
>>> sorted(code.files)
['.gitignore', 'CMakeLists.txt', 'Makefile', 'README.md', 'vdva.c', 'vdva.h', 'vdva_test.c']
>>> "uint32_t vdva_step(" in code.files["vdva.h"]
True
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, replace
from pathlib import Path

import casadi as ca
import numpy as np

from vdva_design.analysis.checks import check_design
from vdva_design.codegen.c_project import c_test_program, cmakelists, makefile, readme
from vdva_design.codegen.c_sources import (
    Context,
    header,
    source,
)
from vdva_design.codegen.casadi_c import casadi_section, compiled_in, updates_in_place
from vdva_design.codegen.law_order import ordered_law, place_outputs
from vdva_design.design import ConfigError, Design
from vdva_design.model.adaptive_absorbers import has_rotor_input
from vdva_design.model.attitude import measurement_function, quaternion_from_angles
from vdva_design.model.discrete_controller import law_step
from vdva_design.model.estimating_absorbers import estimator_cases
from vdva_design.model.layout import Layout, embedded_layout, state_layout, step_layout
from vdva_design.model.rotors import embedded_parameters, embedded_step, rotor_mixer
from vdva_design.model.status_word import step_status_bits
from vdva_design.tuning.resolve import design_fingerprint
from vdva_design.validation import validate_design

__all__ = [
    "CInterface",
    "CheckResult",
    "DesignRejected",
    "GeneratedCode",
    "check_for_codegen",
    "generate",
    "interface",
    "validate_prefix",
    "write_code",
]

_PREFIX_RE = re.compile(r"[a-z][a-z0-9_]{0,23}\Z")
_C_KEYWORDS = {"auto", "break", "case", "char", "const", "continue", "default", "do", "double",
               "else", "enum", "extern", "float", "for", "goto", "if", "inline", "int", "long",
               "register", "restrict", "return", "short", "signed", "sizeof", "static", "struct",
               "switch", "typedef", "union", "unsigned", "void", "volatile", "while"}


@dataclass(frozen=True)
class CheckResult:
    """Outcome of the design checks that gate code generation.

    Attributes
    ----------
    passed : bool
    failures : tuple of str
        One line per failing check.
    source : str
        Which checker ran (``vdva_design.analysis.checks`` or the minimal one of this module).
    """

    passed: bool
    failures: tuple[str, ...] = ()
    source: str = ""


@dataclass(frozen=True)
class CInterface:
    """The C interface of a generated step: names and sizes, in struct member order.

    Every struct holds ``<prefix>_real`` members only, in these orders, so its
    memory is the step's input vector (the generated source checks the sizes).
    ``parameters`` and ``state`` are the vectors' layouts
    (:mod:`~vdva_design.model.layout`: each member's name, unit and meaning);
    ``status_bits`` the bits the step can set, bit → meaning
    (:func:`~vdva_design.model.status_word.step_status_bits`).
    """

    prefix: str
    precision: str
    rotors: bool
    parameters: Layout
    state: Layout
    status_bits: dict = field(default_factory=dict)
    specialised: bool = False
    rotor_speed: bool = False

    @property
    def parameter_names(self) -> tuple[str, ...]:
        """The members of ``<prefix>_params``, in order."""
        return self.parameters.names

    @property
    def state_names(self) -> tuple[str, ...]:
        """The members of ``<prefix>_state``, in order."""
        return self.state.names

    def step_call(self, params: str, rest: str, rotor_speed: str = "rotor_speed") -> str:
        """C call of ``<prefix>_step``: ``params`` (an expression) is passed unless the step
        is specialised (its parameters compiled in); ``rest`` are the other four arguments.
        A step with moving absorbers (``rotor_speed``) takes the rotor speed expression
        ``rotor_speed`` before its last argument, the output."""
        if self.rotor_speed:
            head, _, last = rest.rpartition(", ")
            rest = f"{head}, {rotor_speed}, {last}"
        return f"{self.prefix}_step({'' if self.specialised else params + ', '}{rest})"

    def init_call(self, params: str, state: str) -> str:
        """C call of ``<prefix>_init`` (``params`` dropped when the step is specialised)."""
        return f"{self.prefix}_init({'' if self.specialised else params + ', '}{state})"

    @property
    def real(self) -> str:
        """The C type of every real: ``float`` or ``double``."""
        return self.precision

    @property
    def n_output(self) -> int:
        """Reals in ``<prefix>_output``: the wrench, then F_1..F_4 with rotors."""
        return 4 + (4 if self.rotors else 0)

    @property
    def n_state_storage(self) -> int:
        """Reals in ``<prefix>_state`` (one reserved member when the state is empty)."""
        return max(1, len(self.state_names))


@dataclass(frozen=True)
class GeneratedCode:
    """Files of one ``vdva codegen`` run and what they were made from.

    Attributes
    ----------
    files : dict
        File name → text.
    interface : CInterface
    design : Design
        The design after the --precision/--rate overrides.
    check : CheckResult or None
        None when checks were skipped (``check=False``).
    forced : bool
        The design failed its checks and was generated anyway; the header says so.
    function : casadi.Function
        The step that was generated (the reference for every test of the C).
    fingerprint : str
        :func:`vdva_design.tuning.resolve.design_fingerprint` of ``design``, written in the
        header (``design fingerprint: …``) and the README.
    measurement : casadi.Function or None
        ``(q[4], w[3]) -> y[6]``, :func:`vdva_design.model.attitude.measurement_function`:
        what ``<prefix>_measurement_from_quaternion`` computes.
    step_functions : tuple of casadi.Function
        What ``<prefix>_step`` evaluates behind its guards: the law
        (:func:`vdva_design.model.discrete_controller.law_step`) and the rotor mixer.
    """

    files: dict
    interface: CInterface
    design: Design
    check: CheckResult | None
    forced: bool
    function: ca.Function
    fingerprint: str = ""
    measurement: ca.Function | None = None
    step_functions: tuple = ()

    @property
    def step_operations(self) -> int:
        """CasADi operations (``n_instructions``) of the functions a step runs in the C: the
        law and the rotor mixer (the reference :attr:`function` adds the guards' selects)."""
        return int(sum(f.n_instructions() for f in self.step_functions))


class DesignRejected(RuntimeError):
    """The design failed a check; ``vdva codegen`` exits 1 unless ``--force``."""

    def __init__(self, result: CheckResult):
        self.result = result
        super().__init__("design fails its checks: " + "; ".join(result.failures))


def validate_prefix(prefix: str) -> str:
    """Check ``prefix`` is a lower-case C identifier (≤ 24 chars, not a keyword)."""
    if not isinstance(prefix, str) or not _PREFIX_RE.match(prefix) or prefix in _C_KEYWORDS:
        raise ConfigError("--prefix", "must be a lower-case C identifier of at most 24 characters "
                          f"(letters, digits, _; starting with a letter; not a keyword), got {prefix!r}")
    return prefix


def interface(design: Design, *, prefix: str = "vdva", rotors: bool = True,
              specialised: bool = False) -> CInterface:
    """The :class:`CInterface` of the step generated for ``design``.

    A specialised step keeps every status bit of the default build (the same user code
    compiles against both) but never sets the parameter bits 7 and 10: its parameters
    are the design's, validated when it was generated."""
    moving = has_rotor_input(design)
    bits = step_status_bits(rotors=rotors, rotor_speed=moving,
                            estimators=bool(design.estimated_absorbers()))
    return CInterface(prefix=validate_prefix(prefix), precision=design.controller.precision,
                      rotors=rotors, parameters=embedded_layout(design, rotors=rotors),
                      state=state_layout(design), status_bits=bits,
                      specialised=specialised, rotor_speed=moving)


# --------------------------------------------------------------------------- design checks

def check_for_codegen(design: Design, checked=None) -> CheckResult:
    """Run every check of ``design`` (:func:`vdva_design.analysis.checks.check_design`, the sampled
    loop at the controller rate included) before generating code; ``checked``: that check's
    result already computed for this design (a ``DesignCheck``), not run again."""
    result = check_design(design) if checked is None else checked
    return CheckResult(passed=bool(result.passed), failures=tuple(result.failures()),
                       source="vdva_design.analysis.checks")


# --------------------------------------------------------------------------- generation

def _apply_overrides(design: Design, precision: str | None, rate: float | None) -> Design:
    changes = {}
    if precision is not None:
        changes["precision"] = precision
    if rate is not None:
        changes["rate"] = rate
    if changes:
        design = replace(design, controller=replace(design.controller, **changes))
    return validate_design(design)


def _reference_cases(design: Design, fn: ca.Function, iface: CInterface, count: int = 8):
    """Seeded inputs across the envelope, one NaN case, and the CasADi step's outputs for them."""
    rng = np.random.default_rng(20220235)     # Mathematics 10(2):235
    nxi = len(iface.state_names)
    y = np.column_stack([rng.uniform(-2, 2, (count, 3)), rng.uniform(-0.5, 0.5, (count, 3)),
                         rng.uniform(-2, 2, (count, 3)), rng.uniform(-3, 3, (count, 3))])
    r = rng.uniform(-2, 2, (count, 12))
    xi = rng.uniform(-0.5, 0.5, (count, nxi))
    y[0], r[0], xi[0] = 0.0, 0.0, 0.0            # hover at rest
    y[-1, 3] = np.nan                            # a NaN measurement: safe output, state held
    p = embedded_parameters(design, rotors=iface.rotors)
    dtype = np.float32 if iface.precision == "float" else np.float64
    y, r, xi, p = (a.astype(dtype).astype(np.float64) for a in (y, r, xi, p))
    extra = {}
    if design.estimated_absorbers():    # the estimators where a flying one is
        xi = estimator_cases(iface.state_names, xi, np.array(fn.map(count)(
            y.T, r.T, xi.T, np.tile(p[:, None], (1, count)))[1]).T, rng)
        xi[0] = 0.0
        xi = xi.astype(dtype).astype(np.float64)
    if iface.rotor_speed:      # around the nominal speed, past the clamps, one NaN
        _axis, _k, ab = design.rotor_absorbers()[0]
        w = (ab.omega / ab.harmonic) * rng.uniform(0.5, 1.5, (count, 1))
        w[1] = np.nan
        extra["w"] = w.astype(dtype).astype(np.float64)
    outs = [[], [], [], []]
    for k in range(count):
        res = fn(y[k], r[k], xi[k], p, *([extra["w"][k, 0]] if extra else []))
        for i in range(fn.n_out()):
            outs[i].append(np.array(res[i]).ravel())
    return {"y": y, "r": r, "xi": xi, "p": p, **extra,
            "out": np.array(outs[0]), "xi_next": np.array(outs[1]).reshape(count, nxi),
            "status": np.array(outs[2]).ravel().astype(int),
            "forces": np.array(outs[3]) if iface.rotors else np.zeros((count, 0))}


def _attitude_cases(fn: ca.Function, iface: CInterface, count: int = 8):
    """Seeded quaternions (any yaw, |θ| up to 80°, norms 0.5–2) and body rates, with the
    CasADi conversion's (φ, θ, ψ, φ̇, θ̇, ψ̇) for them: the C test's attitude reference cases."""
    rng = np.random.default_rng(20220236)
    angles = rng.uniform([-math.pi, -1.39, -math.pi], [math.pi, 1.39, math.pi], (count, 3))
    angles[0], angles[1, 1], angles[2, 1] = 0.0, 1.39, -1.39
    q = np.array([quaternion_from_angles(*a) for a in angles]) * rng.uniform(0.5, 2.0, (count, 1))
    w = rng.uniform(-5, 5, (count, 3))
    dtype = np.float32 if iface.precision == "float" else np.float64
    q, w = (a.astype(dtype).astype(np.float64) for a in (q, w))
    return {"att_q": q, "att_w": w,
            "att_out": np.array([np.array(fn(qk, wk)).ravel() for qk, wk in zip(q, w, strict=True)])}


def generate(design: Design, *, prefix: str = "vdva", precision: str | None = None,
             rate: float | None = None, rotors: bool = True, check: bool = True,
             force: bool = False, specialise: bool = False, checked=None) -> GeneratedCode:
    """Generate the embedded C of the controller step of ``design``.

    Parameters
    ----------
    design : Design
    prefix : str
        Prefix of every exported C symbol, file and macro (upper case for macros).
    precision : {"float", "double"}, optional
        Overrides ``design.controller.precision`` (the C type of every real).
    rate : float, optional
        Overrides ``design.controller.rate``, Hz.
    rotors : bool
        Also output the rotor forces of Eq. 1, clipped to [0, max_rotor_force].
    check : bool
        Run :func:`check_for_codegen` first.
    checked : DesignCheck, optional
        ``check_design(design)`` already computed by the caller (the build's design stage):
        used instead of running it again. Only without ``precision`` or ``rate`` overrides.
    force : bool
        Generate even if a check fails; the header then says so.
    specialise : bool
        Compile the design's parameters in as literals (rounded to ``precision`` first):
        ``<prefix>_step(state, meas, setp, out)`` has no parameter struct to load or
        check each step; the equivalence to the reference with the design's parameters
        is tested as for the default build. Regenerate to change a parameter.

    Returns
    -------
    GeneratedCode
        Nothing is written; see :func:`write_code`.

    Raises
    ------
    ConfigError
        Bad prefix, precision or rate.
    DesignRejected
        A check failed and ``force`` is False.
    """
    validate_prefix(prefix)
    if checked is not None and (precision is not None or rate is not None):
        raise ValueError("checked is the check of the design as given: not with a precision or rate override")
    if precision is not None and precision not in ("float", "double"):
        raise ConfigError("--precision", f"must be 'float' or 'double', got {precision!r}")
    design = _apply_overrides(design, precision, rate)
    result = check_for_codegen(design, checked) if check else None
    forced = bool(result is not None and not result.passed)
    if forced and not force:
        raise DesignRejected(result)
    iface = interface(design, prefix=prefix, rotors=rotors, specialised=specialise)
    fn = embedded_step(design, rotors=rotors, name=f"{prefix}_cg_step")   # the reference
    measurement = measurement_function(name=f"{prefix}_cg_measurement")
    law = law_step(design, name=f"{prefix}_cg_law")
    mixer = [rotor_mixer(name=f"{prefix}_cg_mixer")] if rotors else []
    n_core = len(step_layout(design))
    if specialise:
        values = embedded_parameters(design, rotors=rotors)
        if iface.precision == "float":      # the numbers a float build holds
            values = values.astype(np.float32).astype(np.float64)
        law = compiled_in(law, values[:n_core], law.name())
        mixer = [compiled_in(m, values[n_core:], m.name()) for m in mixer]
    ordered = ordered_law(law)         # libm calls first, status conditions apart
    casadi_code = casadi_section([ordered.function, measurement, *mixer], f"{prefix}_cg",
                                  iface.precision, trusted=(0, 2) if rotors else (0,))
    casadi_code = place_outputs(casadi_code, 0, ordered.placement)
    fingerprint = design_fingerprint(design)
    ctx = Context(design=design, iface=iface, check=result, forced=forced,
                             casadi_version=ca.__version__, fingerprint=fingerprint,
                             parameter_values=embedded_parameters(design, rotors=rotors),
                             cases={**_reference_cases(design, fn, iface),
                                    **_attitude_cases(measurement, iface)})
    files = {
        f"{prefix}.h": header(ctx),
        f"{prefix}.c": source(ctx, casadi_code, n_core, flag_bits=ordered.flag_bits,
                              state_in_place=updates_in_place(casadi_code, 0, arg=2, res=1)),
        f"{prefix}_test.c": c_test_program(ctx),
        "Makefile": makefile(ctx),
        "CMakeLists.txt": cmakelists(ctx),
        "README.md": readme(ctx),
        ".gitignore": "build/\n",
    }
    return GeneratedCode(files=files, interface=iface, design=design, check=result,
                         forced=forced, function=fn, fingerprint=fingerprint,
                         measurement=measurement, step_functions=(law, *mixer))


def write_code(code: GeneratedCode, out: str | Path) -> list[Path]:
    """Write the files of ``code`` into folder ``out`` (created); return their paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name in sorted(code.files):
        path = out / name
        path.write_text(code.files[name], encoding="utf-8", newline="\n")
        paths.append(path)
    return paths
