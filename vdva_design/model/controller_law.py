"""The controller law of one discrete step, on inputs already known to be finite and valid.

The steps 1–6 of :mod:`vdva_design.model.discrete_controller` (Eqs. 13–16, the command
filter, the tilt limit before 1/(cos φ cos θ), saturation, the absorbers' exact ZOH map),
from the SymPy model through :func:`vdva_design.model.casadi_bridge.to_casadi`, without the
guards against non-finite inputs. The guarded step of the simulator and the reference of
the C wraps it in those guards (:func:`~vdva_design.model.discrete_controller.discrete_controller`);
the generated C evaluates this law and does the guards in plain C, where a test is a branch
and not a select of every input (:mod:`vdva_design.codegen.c_step`). One law, two wrappers.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import sympy as sp

from vdva_design.design import AXES, Design
from vdva_design.model.absorber_zoh import absorber_zoh_map
from vdva_design.model.adaptive_absorbers import (
    absorber_frequency,
    absorber_span,
    has_rotor_input,
    rotor_speed_guard,
)
from vdva_design.model.casadi_bridge import CasadiEvaluator
from vdva_design.model.equations import (
    axis_law,
    axis_symbols,
    plant_accelerations,
    state_symbols,
    vehicle_symbols,
)
from vdva_design.model.estimating_absorbers import (
    OBSERVER_STATE,
    estimate_omega,
    estimator_update,
    observer_update,
)
from vdva_design.model.frequency_estimator import ESTIMATOR_STATE
from vdva_design.model.layout import state_layout
from vdva_design.model.linearising_frame import linearising_frame, model_mapping
from vdva_design.model.status_word import ADAPTIVE_STATUS_BIT, HELD_STATUS_BIT, UNLOCKED_STATUS_BIT

__all__ = ["Law", "controller_law"]


@dataclass(frozen=True)
class Law:
    """The law's values as CasADi SX expressions.

    Attributes
    ----------
    out : ca.SX (4,)
        (u, τ_φ, τ_θ, τ_ψ) after saturation: N, N·m.
    xi_next : list of ca.SX
        The controller state after the step (absorbers, then the command filter).
    flags : ca.SX
        Σ 2^bit over the status bits the law sets that hold
        (:mod:`~vdva_design.model.status_word`): the frame's limits (3–6, 8), with moving
        absorbers a non-finite rotor speed (11), with estimated ones held (12) and not
        locked (13).
    v : ca.SX (6,)
        Virtual controls v_x … v_ψ of Eq. 14 (N, N·m).
    star : ca.SX (2,)
        (θ*, φ*) of Eqs. 15–16 after the tilt limit, rad.
    attitude_ref : ca.SX (2,)
        (φ_ref, θ_ref) the attitude loops track, rad.
    """

    out: ca.SX
    xi_next: list
    flags: ca.SX
    v: ca.SX
    star: ca.SX
    attitude_ref: ca.SX


def controller_law(design: Design, y, r, xi, par: dict, rotor_speed=None) -> Law:
    """The law of ``design`` on measurement ``y`` (12), setpoint ``r`` (12), controller state
    ``xi`` and parameters ``par`` (name → SX, the names of
    :func:`~vdva_design.model.discrete_controller.parameter_names`); see :class:`Law`.

    ``rotor_speed``: the measured mean rotor speed w (rad/s, SX scalar) of a design with
    moving absorbers (:mod:`vdva_design.model.adaptive_absorbers`: Ω_k, cos Ω_kT, sin Ω_kT
    and k_a computed here; a non-finite w sets status bit 11 and the nominal Ω); None
    without them."""
    counts = design.absorber_counts()
    adaptive = has_rotor_input(design)
    w_s, w_ok = rotor_speed_guard(rotor_speed) if adaptive else (None, None)
    # --- the SymPy law, evaluated on CasADi values through the bridge ---------------
    cas = CasadiEvaluator(model_mapping(y, r, par))
    mapping = cas.mapping

    gains = {a: axis_symbols(a, n) for a, n in zip(AXES, counts, strict=True)}
    tuned = {}      # (axis, k) → (Ω, cos ΩT, sin ΩT, k_a) of this step
    state = state_layout(design)        # the one layout of xi
    blocks = {(a, k): state.block(xi, (a, k)) for a, n in zip(AXES, counts, strict=True)
              for k in range(n)}
    estimators = {(a, k): [blocks[a, k][n] for n in ESTIMATOR_STATE]
                  for a, k, _ in design.estimated_absorbers()}
    observers = {(a, k): [blocks[a, k][n] for n in OBSERVER_STATE]
                 for a, k, _ in design.estimated_absorbers()}
    for a, n in zip(AXES, counts, strict=True):
        g = gains[a]
        mapping[g.beta0] = par[f"beta0_{a}"]
        mapping[g.beta1] = par[f"beta1_{a}"]
        for k in range(n):
            ab = design.axes[a].absorbers[k]
            w_k = estimate_omega(par, a, k, estimators[a, k]) if ab.estimated else w_s
            tuned[a, k] = absorber_frequency(ab, par, a, k, w_k, w_ok, absorber_span(ab, design))
            omega_k, _, _, ka_k = tuned[a, k]
            mapping[g.ka[k]] = ka_k
            # m_a only enters as k_a/m_a = Ω² in η̈, which the ZOH map replaces.
            mapping[g.ma[k]] = ka_k / omega_k ** 2

    # each absorber's (η, η̇ or χ)
    eta = {a: [(blocks[a, k]["eta"], blocks[a, k]["rate"]) for k in range(n)]
           for a, n in zip(AXES, counts, strict=True)}

    e_sym, de_sym = sp.symbols("e_sym de_sym", real=True)

    def axis_v(a, e_val, de_val):
        n = len(eta[a])
        eta_syms = sp.symbols(f"eta_{a}_0:{n}", real=True) if n else ()
        extra = {e_sym: e_val, de_sym: de_val}
        extra.update({s: eta[a][k][0] for k, s in enumerate(eta_syms)})
        v_expr, _ = axis_law(e_sym, de_sym, eta_syms, gains[a])
        return cas(v_expr, extra)

    frame = linearising_frame(design, y, r, list(state.block(xi, ("filter",)).values()), par, cas, axis_v)
    xi_next = []
    held, unlocked = [], []
    if estimators:  # Eq. 3's q̈ at the measured state with this step's (u, τ): the observers'
        u_syms = sp.symbols("u_obs tphi_obs ttheta_obs tpsi_obs", real=True)
        sym = state_symbols()
        accel = [cas(e, {s: frame.out[j] for j, s in enumerate(u_syms)}) for e in plant_accelerations(
            sym[:6], sym[6:], u_syms, (0,) * 6, vehicle_symbols())]
    # Absorbers: the model's exact ZOH map with the error e held over the step.
    for a in AXES:
        for k, (h, dh) in enumerate(eta[a]):
            ab = design.axes[a].absorbers[k]
            omega_k, cos_k, sin_k, _ = tuned[a, k]
            if ab.adaptive:   # the state (η, χ = η̇/Ω_k): Ω = 1 in the map
                omega_k = 1.0
            xi_next += absorber_zoh_map(h, dh, frame.errors[a], omega_k, cos_k, sin_k)
            if ab.estimated:  # its estimator on the observed disturbance force
                i = AXES.index(a)
                force, obs_next = observer_update(par, a, k, observers[a, k], y[6 + i], accel[i])
                _, nxt, hold, unlock = estimator_update(par, a, k, estimators[a, k], force,
                                                        absorber_span(ab, design))
                xi_next += nxt + obs_next
                held.append(hold)
                unlocked.append(unlock)
    xi_next += frame.filter_next
    flags = frame.flags
    if adaptive:
        flags = flags + ca.logic_not(w_ok) * (1 << ADAPTIVE_STATUS_BIT)
    if held:
        flags = (flags + _any(held) * (1 << HELD_STATUS_BIT)
                 + _any(unlocked) * (1 << UNLOCKED_STATUS_BIT))
    return Law(out=frame.out, xi_next=xi_next, flags=flags,
               v=ca.vertcat(*[frame.v[a] for a in AXES]), star=frame.star,
               attitude_ref=frame.attitude_ref)


def _any(values):
    """1 when any of the 0/1 ``values`` is 1."""
    out = values[0]
    for v in values[1:]:
        out = ca.logic_or(out, v)
    return out
