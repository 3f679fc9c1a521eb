"""The C of ``<prefix>_step``: the guards in plain C around CasADi's law and rotor mixer.

The reference is the guarded step of :func:`vdva_design.model.rotors.embedded_step`, in which
every guard is a select of every input (SX ``if_else`` evaluates both branches: ~400
instructions a step on the host). Here each guard is one test, the same test:

* finite: ``|v_0 + … + v_{n-1}| < ∞``, summed in the same order as the reference's
  ``_all_finite`` (so the same finite vectors whose sum overflows are refused);
* the parameters: finite, and m, g and every absorber's Ω > 0 (bit 7);
* a good step (finite measurement and setpoint, valid parameters) runs the law
  (:func:`vdva_design.model.discrete_controller.law_step`, CasADi's ``casadi_f0``) on the
  structs themselves (each is an array of reals, checked in the source), its status bits
  3–6 and 8 in ``flags``; a bad one gives the safe output u = m g, τ = 0 (m, g the design's
  when the parameters are invalid) with the state held; a non-finite state is reset to zero
  first (bit 2), as the reference's ``xi_s``;
* the rotor parameters: l, d in (0, ∞) and F_max > 0, else the design's (bit 10); the
  mixer (:func:`vdva_design.model.rotors.rotor_mixer`, ``casadi_f2``) clips F_1..F_4 (bit 9).

So a step reads its inputs once, tests each guard once, and never evaluates the law it
discards. The C test and the equivalence tests compare it with the reference.

A *specialised* step (``vdva codegen --specialise``) has the design's parameters compiled
into the law and the mixer: ``<prefix>_step(state, meas, setp, out)`` has no parameter
struct, so the parameter guards (bits 7 and 10) go, and its safe output is the design's
u = m g. Every other guard is the same test.
"""

from __future__ import annotations

from typing import Any

from vdva_design.model.status_word import STATUS_WORD

__all__ = ["status_macro", "status_macros", "step_definition"]


def status_macro(P: str, bit: int) -> str:
    """The C macro ``<P>_STATUS_<macro>`` of status bit ``bit``
    (:data:`~vdva_design.model.status_word.STATUS_WORD`)."""
    return f"{P}_STATUS_{next(b.macro for b in STATUS_WORD if b.bit == bit)}"


def status_macros(P: str) -> dict[str, str]:
    """Short name → C macro of every status bit, for prefix ``P`` (upper case)."""
    return {b.name: status_macro(P, b.bit) for b in STATUS_WORD}


def _finite_helpers(p: str, precision: str, sizes) -> str:
    """``<p>_finite<n>(v)`` for each n in ``sizes``: the reference's finiteness test of n
    reals; unrolled (one load-and-add per entry), or with ``-Os`` one loop (the same sums in
    the same order: ~20 bytes instead of 8 a term on a Cortex-M4F)."""
    fabs = "fabsf" if precision == "float" else "fabs"
    sizes = sorted(set(sizes))
    parts = ["/* 1 when |v[0] + ... + v[n-1]| < inf, summed left to right as the reference step's\n"
             "   guard: a NaN or +-Inf entry makes the sum NaN or +-Inf. */",
             "#if defined(__OPTIMIZE_SIZE__)     /* -Os: one loop */",
             f"static int {p}_finite(const {p}_real *v, int n) {{\n  {p}_real s = v[0];\n"
             f"  int i;\n  for (i = 1; i < n; ++i) s += v[i];\n  return {fabs}(s) < ({p}_real)INFINITY;\n}}",
             *(f"#define {p}_finite{n}(v) {p}_finite((v), {n})" for n in sizes),
             "#else                               /* unrolled */"]
    for n in sizes:     # continuation lines start with "+"
        lines, line = [], f"  return {fabs}(v[0]"
        for i in range(1, n):
            if len(line) + len(f" + v[{i}]") > 92:
                lines.append(line)
                line = "     "
            line += f" + v[{i}]"
        lines.append(line + f") < ({p}_real)INFINITY;")
        parts.append(f"static inline int {p}_finite{n}(const {p}_real *v) {{\n" + "\n".join(lines) + "\n}")
    parts.append("#endif")
    return "\n".join(parts) + "\n"


def step_definition(p: str, P: str, iface: Any, n_core: int, in_place: bool = False,
                    safe_thrust: str = "", flag_bits=None) -> str:
    """The definition of ``<p>_step`` for the C interface ``iface``, after the finite tests
    it calls.

    ``n_core``: the parameters of the law (the rotor parameters follow them). ``in_place``:
    the law writes the next state over the state (each entry read before it is written,
    :func:`vdva_design.codegen.casadi_c.updates_in_place`), else into a buffer copied after.
    ``safe_thrust``: the C literal of the design's m g, N, for a specialised ``iface``.
    ``flag_bits``: the status bit of each condition (0 or 1) the law outputs, turned into
    the status word with integer operations; None: the law's flags are one real, bits summed.
    """
    decl_flags, law_flags = _flag_parts(p, flag_bits)
    if iface.specialised:
        return _specialised_definition(p, P, iface, in_place, safe_thrust, decl_flags, law_flags)
    m = status_macros(P)
    nxi = len(iface.state_names)
    valid = " &&\n        ".join(f"params->{n} > 0" for n in iface.parameters.positive_names()
                                   if iface.parameters.index(n) < n_core)
    decl_xi, state_check, law_state, copy_state = _state_parts(p, P, nxi, in_place, "NULL, ")
    rotors = ""
    decl_rotors = ""
    if iface.rotors:
        decl_rotors = f"  {p}_real clipped = 0;\n  int ok_rotor;\n"
        rotors = f"""\
  /* Eq. 1: the rotor forces of the output, clipped to [0, max_rotor_force] */
  ok_rotor = params->arm_length > 0 && params->arm_length < ({p}_real)INFINITY &&
             params->drag_coefficient > 0 && params->drag_coefficient < ({p}_real)INFINITY &&
             params->max_rotor_force > 0;
  /* the last three members, (arm_length, drag_coefficient, max_rotor_force): the mixer's input */
  arg[1] = (const {p}_real *)(const void *)(ok_rotor ? params : &{p}_design_params) + {n_core};
  if (!ok_rotor) status |= {m['rotor_parameters_invalid']};
  arg[0] = wrench;
  res[0] = out->rotor_force;
  res[1] = &clipped;
  casadi_f2(arg, res, 0, 0, 0);
  if (clipped != 0) status |= {m['rotor_clipped']};
"""
    sizes = [12, n_core, *([nxi] if nxi else [])]
    safe = (f"    const {p}_params *q =\n        (status & {m['parameters_nonfinite']}) != 0u ? "
            f"&{p}_design_params : params;\n"
            "    out->u = q->m * q->g;\n")
    # with moving absorbers the law's fifth input is the rotor speed; it guards it itself
    # (a non-finite one: the nominal Ω and bit 11 in its flags)
    moving = iface.rotor_speed
    bad = (f"({m['measurement_nonfinite']} | {m['setpoint_nonfinite']} |\n"
           f"                {m['parameters_nonfinite']})")
    law = _law_block(p, f"(status & {bad}) == 0u", "the law (Eqs. 13-16, absorbers' exact ZOH map)",
                     ("meas", "setp", "state", "params", *(["&rotor_speed"] if moving else [])),
                     law_state, copy_state, "safe output, state held", safe, law_flags)
    rotor_arg = f"{p}_real rotor_speed, " if moving else ""
    return _finite_helpers(p, iface.precision, sizes) + f"""
uint32_t {p}_step(const {p}_params *params, {p}_state *state, const {p}_measurement *meas,
{' ' * (len(p) + 15)}const {p}_setpoint *setp, {rotor_arg}{p}_output *out) {{
  const {p}_real *arg[{5 if moving else 4}];
  {p}_real *res[3];
  {p}_real *wrench;
{decl_flags}{decl_xi}{decl_rotors}  uint32_t status = 0;
  if (!params || !state || !meas || !setp || !out) return {m['null_argument']};
  wrench = ({p}_real *)(void *)out;     /* u, tau_phi, tau_theta, tau_psi */
  /* the guards' results are kept in the status word only (fewer registers live) */
  if (!{p}_finite12((const {p}_real *)(const void *)meas))
    status |= {m['measurement_nonfinite']};
  if (!{p}_finite12((const {p}_real *)(const void *)setp))
    status |= {m['setpoint_nonfinite']};
  if (!({p}_finite{n_core}((const {p}_real *)(const void *)params) &&
        {valid}))
    status |= {m['parameters_nonfinite']};
{state_check}{law}{rotors}  return status;
}}
"""


def _state_parts(p: str, P: str, nxi: int, in_place: bool,
                 init_params: str) -> tuple[str, str, str, str]:
    """The step's state handling: its declarations, the reset of a non-finite state (bit 2),
    the law's state output and the copy after the law (empty when updated in place).

    The reset calls ``<p>_init`` (``init_params``: its arguments before the state, ``"NULL, "``
    when it takes a parameter struct: it then leaves the caller's parameters alone): the same zero state, and
    on a Cortex-M4F (-Os) 10 B less code and two core registers fewer saved (8 B of stack)
    than copying a zero struct in the step."""
    m = status_macros(P)
    decl_xi = f"  {p}_real xi_next[{nxi}];\n  int i;\n" if nxi and not in_place else ""
    state_check = (f"""\
  if (!{p}_finite{nxi}((const {p}_real *)(const void *)state)) {{   /* reset to zero */
    {p}_init({init_params}state);
    status |= {m['state_nonfinite']};
  }}
""" if nxi else "")
    if not nxi:
        law_state, copy_state = "    res[1] = 0;\n", ""
    elif in_place:       # each entry is read before it is written
        law_state, copy_state = f"    res[1] = ({p}_real *)(void *)state;\n", ""
    else:
        law_state = "    res[1] = xi_next;\n"
        copy_state = f"    for (i = 0; i < {nxi}; ++i) (({p}_real *)(void *)state)[i] = xi_next[i];\n"
    return decl_xi, state_check, law_state, copy_state


def _flag_parts(p: str, flag_bits) -> tuple[str, tuple[str, str, str]]:
    """The declaration of the law's status output and (its ``res[2]`` line, the call, the
    status update): with ``flag_bits`` the law returns its status bits
    (:func:`vdva_design.codegen.law_order.place_outputs`), else it stores one real."""
    if flag_bits is None:
        return (f"  {p}_real flags = 0;\n",
                ("    res[2] = &flags;\n", "    casadi_f0(arg, res, 0, 0, 0);\n",
                 "    status |= (uint32_t)flags;\n"))
    return ("", ("", "    status |= (uint32_t)casadi_f0(arg, res, 0, 0, 0);   /* bits 3-6, 8 */\n", ""))


def _law_block(p: str, cond: str, note: str, args, law_state: str, copy_state: str,
               safe_note: str, safe_thrust: str, law_flags: tuple[str, str, str]) -> str:
    """``if (cond) {{ the law on args }} else {{ the safe output }}``: the law's inputs are
    the structs ``args`` (arrays of reals), its outputs the wrench, the next state and the
    status conditions (``law_flags``: the output's C and the status update, :func:`_flag_parts`)."""
    inputs = "".join(f"    arg[{i}] = (const {p}_real *)(const void *)%s;\n" % a for i, a in enumerate(args))
    return f"""\
  /* {note} */
  if ({cond}) {{
{inputs}    res[0] = wrench;
{law_state}{law_flags[0]}{law_flags[1]}{copy_state}{law_flags[2]}  }} else {{       /* {safe_note} */
{safe_thrust}    out->tau_phi = 0;
    out->tau_theta = 0;
    out->tau_psi = 0;
  }}
"""


def _specialised_definition(p: str, P: str, iface: Any, in_place: bool, safe_thrust: str,
                            decl_flags: str, law_flags) -> str:
    """``<p>_step(state, meas, setp, out)`` of a specialised ``iface``: the parameters are
    literals of the law and the mixer, so only the measurement, setpoint and state are tested."""
    m = status_macros(P)
    nxi = len(iface.state_names)
    decl_xi, state_check, law_state, copy_state = _state_parts(p, P, nxi, in_place, "")
    decl_rotors, rotors = "", ""
    if iface.rotors:
        decl_rotors = f"  {p}_real clipped = 0;\n"
        rotors = f"""\
  /* Eq. 1: the rotor forces of the output, clipped to [0, max_rotor_force] */
  arg[0] = wrench;
  res[0] = out->rotor_force;
  res[1] = &clipped;
  casadi_f2(arg, res, 0, 0, 0);
  if (clipped != 0) status |= {m['rotor_clipped']};
"""
    moving = iface.rotor_speed
    bad = f"({m['measurement_nonfinite']} | {m['setpoint_nonfinite']})"
    law = _law_block(p, f"(status & {bad}) == 0u", "the law (Eqs. 13-16), the design's numbers compiled in",
                     ("meas", "setp", "state", *(["&rotor_speed"] if moving else [])), law_state,
                     copy_state, "safe output u = m g, state held", f"    out->u = {safe_thrust};\n",
                     law_flags)
    rotor_arg = f"{p}_real rotor_speed, " if moving else ""
    return _finite_helpers(p, iface.precision, [12, *([nxi] if nxi else [])]) + f"""
uint32_t {p}_step({p}_state *state, const {p}_measurement *meas, const {p}_setpoint *setp,
{' ' * (len(p) + 15)}{rotor_arg}{p}_output *out) {{
  const {p}_real *arg[{4 if moving else 3}];
  {p}_real *res[3];
  {p}_real *wrench;
{decl_flags}{decl_xi}{decl_rotors}  uint32_t status = 0;
  if (!state || !meas || !setp || !out) return {m['null_argument']};
  wrench = ({p}_real *)(void *)out;     /* u, tau_phi, tau_theta, tau_psi */
  /* the guards' results are kept in the status word only (fewer registers live) */
  if (!{p}_finite12((const {p}_real *)(const void *)meas))
    status |= {m['measurement_nonfinite']};
  if (!{p}_finite12((const {p}_real *)(const void *)setp))
    status |= {m['setpoint_nonfinite']};
{state_check}{law}{rotors}  return status;
}}
"""
