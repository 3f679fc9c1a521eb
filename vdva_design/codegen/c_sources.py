"""Text of the generated files: header, source around CasADi's step, C test, build files.

Everything here is a pure function of a :class:`Context` (no time stamps, no paths),
so regeneration is byte-identical. :mod:`vdva_design.codegen.generate` builds the context.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from vdva_design.codegen.c_attitude import (
    attitude_declarations,
    attitude_definitions,
    convention_comment,
)
from vdva_design.codegen.c_step import status_macro, step_definition
from vdva_design.design import Design
from vdva_design.model.status_word import (
    ADAPTIVE_STATUS_BIT,
    NULL_ARGUMENT_STATUS_BIT,
    PARAMETER_STATUS_BIT,
    ROTOR_PARAMETER_STATUS_BIT,
    STATUS_MEANINGS,
)

__all__ = [
    "Context",
    "header",
    "source",
]


@dataclass(frozen=True)
class Context:
    """What the templates need: the design, its C interface and the reference cases."""

    design: Design
    iface: Any                      # codegen.CInterface
    check: Any                      # codegen.CheckResult or None
    forced: bool
    casadi_version: str
    parameter_values: np.ndarray
    cases: dict
    fingerprint: str = ""           # resolve.design_fingerprint(design)

    @property
    def p(self) -> str:
        return self.iface.prefix

    @property
    def P(self) -> str:
        return self.iface.prefix.upper()


# --------------------------------------------------------------------------- names and units

#: Members of ``<prefix>_measurement`` (the step's ``y``): m, rad, m/s, rad/s.
MEASUREMENT_NAMES = ("x", "y", "z", "phi", "theta", "psi", "dx", "dy", "dz", "dphi", "dtheta", "dpsi")
#: Members of ``<prefix>_setpoint`` (the step's ``r``).
SETPOINT_NAMES = ("x", "dx", "ddx", "y", "dy", "ddy", "z", "dz", "ddz", "psi", "dpsi", "ddpsi")
#: Wrench members of ``<prefix>_output``: N, N·m.
OUTPUT_NAMES = ("u", "tau_phi", "tau_theta", "tau_psi")

_MEAS_DOC = {"x": "m", "y": "m", "z": "m", "phi": "rad, roll", "theta": "rad, pitch",
             "psi": "rad, yaw", "dx": "m/s", "dy": "m/s", "dz": "m/s", "dphi": "rad/s",
             "dtheta": "rad/s", "dpsi": "rad/s"}
_SET_DOC = {"x": "x*, m", "dx": "d(x*)/dt, m/s", "ddx": "d2(x*)/dt2, m/s^2", "y": "y*, m",
            "dy": "d(y*)/dt, m/s", "ddy": "d2(y*)/dt2, m/s^2", "z": "z*, m", "dz": "d(z*)/dt, m/s",
            "ddz": "d2(z*)/dt2, m/s^2", "psi": "psi*, rad", "dpsi": "d(psi*)/dt, rad/s",
            "ddpsi": "d2(psi*)/dt2, rad/s^2"}
_OUT_DOC = {"u": "total thrust, N (Eq. 13), along +z_B",
            "tau_phi": "roll torque, N m; body moment about x_B is -tau_phi",
            "tau_theta": "pitch torque, N m; body moment about y_B is -tau_theta",
            "tau_psi": "yaw torque, N m; body moment about z_B is -tau_psi"}

def _literal(value: float, precision: str) -> str:
    """A C literal of ``value``, exact in ``precision`` (INFINITY for +inf)."""
    value = float(value)
    if math.isinf(value):
        return "INFINITY" if value > 0 else "-INFINITY"
    if precision == "float":
        return f"{float(np.float32(value)):.9e}f"
    return repr(value) if ("e" in repr(value) or "." in repr(value)) else repr(value) + ".0"


def _comment(text: str) -> str:
    return text.replace("*/", "* /")


def _members(names, docs, indent="    ") -> str:
    width = max(len(n) for n in names) + 1
    return "\n".join(f"{indent}@REAL@ {(n + ';').ljust(width)} /* {_comment(docs(n))} */"
                     for n in names)


# --------------------------------------------------------------------------- header

def header(ctx: Context) -> str:
    """``<prefix>.h``: the stable API (types, sizes, status bits, init and step)."""
    p, P, it, d = ctx.p, ctx.P, ctx.iface, ctx.design
    c = d.controller
    counts = ", ".join(f"{a} {n}" for a, n in zip(("x", "y", "z", "phi", "theta", "psi"),
                                                   d.absorber_counts(), strict=True))
    if ctx.check is None:
        check = " * Design checks: not run.\n"
    elif ctx.check.passed:
        check = f" * Design checks: all passed ({_comment(ctx.check.source)}).\n"
    else:
        check = (" * FORCED: this design FAILS its checks and was generated with --force:\n" +
                 "".join(f" *   - {_comment(f)}\n" for f in ctx.check.failures))
    # the bits the step can set, then the C's own (a NULL argument)
    bits = {**dict(sorted(it.status_bits.items())),
            NULL_ARGUMENT_STATUS_BIT: STATUS_MEANINGS[NULL_ARGUMENT_STATUS_BIT]}
    status = "\n".join(f"#define {status_macro(P, b)} (1u << {b}) /* {_comment(t)} */"
                       for b, t in bits.items())
    state_members = (_members(it.state_names, it.state.describe) if it.state_names else
                     "    @REAL@ reserved; /* the design has no controller state */")
    forces = ("\n    @REAL@ rotor_force[4]; /* F_1..F_4 of Eq. 1, each in [0, max_rotor_force], N */"
              if it.rotors else "")
    forced_macro = f"#define {P}_FORCED {1 if ctx.forced else 0}"
    n_params = "" if it.specialised else f"#define {P}_N_PARAMS {len(it.parameter_names)}\n"
    convention = convention_comment(p)
    params = "" if it.specialised else f"{p}_params params;  "
    use = (f"{params}{p}_state state;  {p}_output out;\n"
           f" *     {it.init_call('&params', '&state')};\n"
           " *     for (;;) { uint32_t status = "
           f"{it.step_call('&params', '&state, &meas, &setp, &out')}; ... }}")
    text = f"""\
/* {p}.h: embedded controller step of the vdva design "{_comment(d.name)}".
 *
 * Generated by vdva (vdva codegen) with CasADi {ctx.casadi_version}; do not edit.
 * Quadrotor motion control with virtual dynamic vibration absorbers
 * (Beltran-Carbajal et al., Mathematics 10(2):235, 2022, Eqs. 1, 3, 13-16).
 *
 * design fingerprint: {ctx.fingerprint} (vdva design prints the same for this design)
 * Design: rate {c.rate:g} Hz, {it.real} precision, absorbers per axis: {counts};
 * attitude-reference derivatives: {c.attitude_reference}; attitude model: {c.attitude_model}{
    '; rotor forces of Eq. 1' if it.rotors else ''}.
{check} *
{convention}
 *
 * Use: call {p}_init() once, then {p}_step() every {1.0 / c.rate:g} s with the latest
 * measurement and setpoint; apply the returned output until the next step.
 *
 *     {use}
 *
 * The step is one flat function: no heap, no recursion, no global state (all of it is
 * in {p}_state, owned by the caller), reentrant; only <math.h> is needed.
 * Non-finite inputs give the safe output u = m g, tau = 0 with the state held (or reset
 * if it is itself non-finite), flagged in the returned status word. Every real is a
 * {p}_real; every struct is an array of them in member order (checked in {p}.c).
{_signature_note(ctx)} */
#ifndef {P}_H
#define {P}_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {{
#endif

/** The real type of the generated code (CasADi's casadi_real). */
typedef {it.real} {p}_real;

{forced_macro} /* 1: generated with --force although a design check failed */
#define {P}_SPECIALISED {1 if it.specialised else 0} /* 1: the design's parameters compiled in */
#define {P}_RATE_HZ {_literal(c.rate, 'double')} /* controller rate, Hz */
{n_params}{_rotor_speed_macro(ctx)}#define {P}_N_STATE {len(it.state_names)}
#define {P}_N_OUTPUT {it.n_output}

/* Bits of the status word returned by {p}_step(). */
{status}

/** Measured state (Eq. 3 order). */
typedef struct {{
{_members(MEASUREMENT_NAMES, _MEAS_DOC.get)}
}} {p}_measurement;

/** Setpoint: planned x, y, z, psi with their first and second derivatives. */
typedef struct {{
{_members(SETPOINT_NAMES, _SET_DOC.get)}
}} {p}_setpoint;

/** Controller output, held until the next step. */
typedef struct {{
{_members(OUTPUT_NAMES, _OUT_DOC.get)}{forces}
}} {p}_output;

/** Controller state: absorbers (exact ZOH) and command filter; zero at rest. */
typedef struct {{
{state_members}
}} {p}_state;

{_api_declarations(ctx)}
{attitude_declarations(p)}
#ifdef __cplusplus
}}
#endif

#endif /* {P}_H */
"""
    return text.replace("@REAL@", f"{p}_real")


def _signature_note(ctx: Context) -> str:
    p, it = ctx.p, ctx.iface
    if not it.specialised:
        return (f" * The function signatures are stable; the members of {p}_params and {p}_state\n"
                " * follow the design (absorbers per axis, command filter).\n")
    values = "".join(f" *   {n} = {_literal(v, it.precision)}  ({_comment(it.parameters.describe(n))})\n"
                     for n, v in zip(it.parameter_names, ctx.parameter_values, strict=True))
    bits = ", ".join(status_macro(ctx.P, b) for b in (PARAMETER_STATUS_BIT, ROTOR_PARAMETER_STATUS_BIT)
                     if b in it.status_bits)
    return (" * SPECIALISED (vdva codegen --specialise): the design's parameters are compiled in;\n"
            f" * regenerate to change one. The step never sets {bits}. The values:\n"
            + values +
            f" * The function signatures are stable; the members of {p}_state follow the design.\n")


def _api_declarations(ctx: Context) -> str:
    """The declarations of ``<prefix>_init`` and ``<prefix>_step`` (and of the parameter
    struct, unless the step is specialised)."""
    p, P, it = ctx.p, ctx.P, ctx.iface
    pad = " " * (len(p) + 15)
    if it.specialised:
        return f"""\
/** Set *state to rest (zero); NULL is ignored. */
void {p}_init({p}_state *state);

/** One controller step (period 1/{P}_RATE_HZ s), the design's parameters compiled in.
 *  Reads *meas, *setp and *state; writes *out and the next *state (*state may be
 *  updated in place). Returns the status word ({P}_STATUS_* bits; 0 = nominal).
 *  Outputs are always finite.{_rotor_speed_doc(ctx)} */
uint32_t {p}_step({p}_state *state, const {p}_measurement *meas, const {p}_setpoint *setp,
{pad}{p + '_real rotor_speed, ' if it.rotor_speed else ''}{p}_output *out);
"""
    return f"""\
/** Step parameters: the design's values from {p}_init(); derived entries
 *  (cos, sin of Omega T, the filter map) must stay consistent with the rate. */
typedef struct {{
{_members(it.parameter_names, it.parameters.describe)}
}} {p}_params;

/** Fill *params with the design's values and set *state to rest (zero).
 *  Either pointer may be NULL to skip it. */
void {p}_init({p}_params *params, {p}_state *state);

/** One controller step (period 1/{P}_RATE_HZ s).
 *  Reads *params, *meas, *setp and *state; writes *out and the next *state
 *  (*state may be updated in place). Returns the status word ({P}_STATUS_* bits;
 *  0 = nominal). Outputs are always finite for finite parameters.{_rotor_speed_doc(ctx)} */
uint32_t {p}_step(const {p}_params *params, {p}_state *state, const {p}_measurement *meas,
{pad}const {p}_setpoint *setp, {p + '_real rotor_speed, ' if it.rotor_speed else ''}{p}_output *out);
"""


def _rotor_speed_macro(ctx: Context) -> str:
    """``<P>_NOMINAL_ROTOR_SPEED`` with moving absorbers: the first one at its nominal Ω, rad/s."""
    if not ctx.iface.rotor_speed:
        return ""
    _axis, _k, ab = ctx.design.rotor_absorbers()[0]
    return (f"#define {ctx.P}_NOMINAL_ROTOR_SPEED {_literal(ab.omega / ab.harmonic, 'double')} "
            "/* rad/s: the first moving absorber at its nominal omega */\n")


def _rotor_speed_doc(ctx: Context) -> str:
    """What the rotor speed argument is (with moving absorbers)."""
    return "" if not ctx.iface.rotor_speed else f"""
 *  rotor_speed: the measured mean rotor speed, rad/s (the mean of the four rotors'
 *  speed magnitudes, e.g. from ESC telemetry). Each absorber with source "rotor" is
 *  tuned to Omega_k = harmonic * rotor_speed clamped to [omega_min, omega_max] of
 *  {ctx.p}_params, with cos, sin of Omega_k T computed in the step; its state holds
 *  (eta, deta/Omega_k). A non-finite rotor_speed puts those absorbers at their nominal
 *  omega (the cos, sin members) and sets {status_macro(ctx.P, ADAPTIVE_STATUS_BIT)}."""


# --------------------------------------------------------------------------- source

def source(ctx: Context, casadi_code: str, n_core: int, *, state_in_place: bool = False,
           flag_bits=None) -> str:
    """``<prefix>.c``: CasADi's law, mixer and conversion (all static) and the API of
    ``<prefix>.h`` around them: the guards of ``<prefix>_step`` in plain C
    (:mod:`vdva_design.codegen.c_step`); ``n_core`` parameters are the law's;
    ``state_in_place``: the law may write the next state over the state it reads;
    ``flag_bits``: the status bit of each condition the law outputs
    (:func:`vdva_design.codegen.law_order.ordered_law`; None: one real, its flags)."""
    p, P, it = ctx.p, ctx.P, ctx.iface
    nout = it.n_output
    parts = "law, rotor mixer and attitude conversion" if it.rotors else "law and attitude conversion"
    return f"""\
/* {p}.c: the controller step behind {p}.h. Generated by vdva; do not edit.
 *
 * Part 1 is CasADi's C for the {parts} (CasADi {ctx.casadi_version},
 * casadi_real = {it.real}), post-processed by vdva: every CasADi symbol made static, CasADi's
 * external-function API (checkout, sparsity, names) dropped, unused parameters voided, the
 * law's and mixer's tests for NULL inputs dropped (the step passes its structs){
        ', single-precision <math.h> functions' if it.precision == 'float' else ''}; the law's
 * operations ordered libm calls first, then the next state that needs none (fewer values live
 * across the calls), {'its status bits ORed as integers and returned' if flag_bits is not None
                           else 'its status bits summed in one real'}.
 * Part 2 is the API: {p}_init, {p}_step (the guards, in plain C) and the attitude conversion.
 */
#include <stddef.h>   /* NULL */
#include "{p}.h"

#define casadi_real {p}_real
#define casadi_int int

/* ===== Part 1: CasADi-generated law ======================================== */

{casadi_code}

/* ===== Part 2: API ========================================================= */

/* Every struct is an array of {p}_real in member order (no padding): checked here. */
typedef char {p}_check_measurement[sizeof({p}_measurement) == 12 * sizeof({p}_real) ? 1 : -1];
typedef char {p}_check_setpoint[sizeof({p}_setpoint) == 12 * sizeof({p}_real) ? 1 : -1];
typedef char {p}_check_output[sizeof({p}_output) == {nout} * sizeof({p}_real) ? 1 : -1];
typedef char {p}_check_state[sizeof({p}_state) == {it.n_state_storage} * sizeof({p}_real) ? 1 : -1];
{_init_definition(ctx)}
{step_definition(p, P, it, n_core, state_in_place, _safe_thrust(ctx), flag_bits)}
{attitude_definitions(p)}"""


def _init_definition(ctx: Context) -> str:
    """``<prefix>_init`` (and the design's parameter struct it copies, unless specialised)."""
    p, it = ctx.p, ctx.iface
    rest = f"""\
  if (state) {{
    static const {p}_state rest;   /* zero-initialised */
    *state = rest;
  }}
}}
"""
    if it.specialised:
        return f"void {p}_init({p}_state *state) {{\n" + rest
    defaults = ",\n".join(f"    {_literal(v, it.precision)} /* {n} */"
                          for n, v in zip(it.parameter_names, ctx.parameter_values, strict=True))
    return f"""\
typedef char {p}_check_params[sizeof({p}_params) == {len(it.parameter_names)} * sizeof({p}_real) ? 1 : -1];

static const {p}_params {p}_design_params = {{
{defaults}
}};

void {p}_init({p}_params *params, {p}_state *state) {{
  if (params) *params = {p}_design_params;
""" + rest


def _safe_thrust(ctx: Context) -> str:
    """The C literal of the design's m g (N) as the default build computes it from its
    parameters (in float, the float product of the float m and g)."""
    m, g = (ctx.parameter_values[ctx.iface.parameters.index(n)] for n in ("m", "g"))
    if ctx.iface.precision == "float":
        return _literal(np.float32(m) * np.float32(g), "float")
    return _literal(float(m) * float(g), "double")
