r"""The largest motor lag of the whole vehicle in hover: the cascade and the yaw, sampled exactly.

The per-axis limits of :mod:`vdva_design.analysis.robustness` judge each loop of Eq. 14
alone. Flown on the rigid body (:mod:`vdva_design.sim.rigid_body`) two couplings lower
the lag a vehicle tolerates, and the design check has to see them:

* **the cascade.** x and y act through the attitude loops: v_x, v_y set θ*, φ* (Eqs.
  15–16), which the command filter smooths and the φ, θ loops track with the motor lag
  in series. A slow attitude loop is a lag in the x, y loops; x, y feed back into the
  attitude references. On the 0.5 kg vehicle this alone moves the onset from the φ
  loop's 27 ms to 21 ms.
* **the yaw.** With ``controller.attitude_model = "paper"``, Eq. 13 treats the Euler
  rates as body rates. On the rigid body at yaw ψ and level attitude the torques give
  ë = W(0, ψ)⁻¹ J⁻¹ τ (:mod:`vdva_design.model.attitude_law`), a rotation by ψ between the
  φ and θ loops: det(I + R(−ψ) diag(L_φ, L_θ)) = 1 + cos ψ (L_φ + L_θ) + L_φ L_θ, so for
  equal loops each sees L e^{±jψ}, a phase loss of ψ. At |ψ| = 0.5 rad (Scenario 1's
  yaw) the 0.5 kg vehicle tolerates 17 ms instead of 21, the 5 kg one 10 ms instead of
  36. With ``attitude_model = "rigid-body"`` the law inverts W and the yaw drops out.

The model: the discrete controller step itself (:func:`vdva_design.model.discrete_controller.law_step`,
the step the C runs and the simulator flies) linearised at hover by CasADi, around a
plant linearised at level hover at yaw ψ: Eq. 3's translational rows (exact on the rigid
body in this angle convention), the rigid body's rotational rows ë = W(0, ψ)⁻¹ J⁻¹ τ, and
the rotors' first-order lag τ on every rotor force (the lag acts on the rotor speed ω and
thrust is k_f ω², so around hover δF = 2 k_f ω₀ δω follows δF_cmd with the same τ; the
allocation of Eq. 1 is linear, so the wrench (u, τ_φ, τ_θ, τ_ψ) lags by τ as a whole). The
plant is held over each period T exactly (matrix exponential), so the sample-and-hold is
exact, not T/2. Stable iff the one-period map's spectral radius is below 1.

At hover the map splits into three blocks: {x, y, φ, θ} (the cascade, and the yaw
mixing), {z} and {ψ}; the last two are the per-axis loops of
:mod:`vdva_design.analysis.sampled_lag` again. :func:`hover_lag_limit` is the limit of the
coupled block, the least over yaws 0 … ``yaw_max``.

What it does not model (measured on the rigid body, ``tests/test_lag_onset.py``): the
rotors' speed limits and a yaw demand beyond the rotors' authority c·u (the 1.5 kg
vehicle's build scenario saturates its rotors in yaw before any loop loses stability),
and the tilt of a manoeuvre (the linearisation is at level attitude).

Examples
--------
>>> from vdva_design.design import paper_design
>>> d = paper_design()
>>> round(hover_lag_limit(d, yaw_max=0.0) * 1e3, 2)     # ms: the θ loop's 2.07, less the cascade
2.09
>>> hover_lag_limit(d, yaw_max=0.5) < 1e-3                # Scenario 1's yaw: below 1 ms
True
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from vdva_design.analysis.delay_margin import _phi
from vdva_design.analysis.sampled_lag import first_instability
from vdva_design.analysis.thresholds import THRESHOLDS
from vdva_design.design import Design
from vdva_design.model.attitude_law import kinematic_matrix
from vdva_design.model.discrete_controller import initial_state, law_step, state_names, step_parameters
from vdva_design.model.layout import state_layout

__all__ = ["COUPLED_AXES", "controller_block", "full_jacobians", "hover_lag_limit",
           "hover_lag_radius", "hover_map"]

#: The axes the hover loop couples (the cascade x → θ, y → φ; the yaw mixes φ and θ).
COUPLED_AXES = ("x", "y", "phi", "theta")

#: Measurements of the coupled block, in the step's y: x, y, φ, θ, ẋ, ẏ, φ̇, θ̇.
_Y_BLOCK = [0, 1, 3, 4, 6, 7, 9, 10]
#: Outputs of the coupled block, in the step's out (u, τ_φ, τ_θ, τ_ψ): τ_φ, τ_θ.
_OUT_BLOCK = [1, 2]
#: Command-filter states (they belong to φ, θ).
_FILTER_STATES = ("phi_c", "dphi_c", "theta_c", "dtheta_c")
#: Yaws tried, as fractions of ``yaw_max``.
_YAW_FRACTIONS = (0.0, 0.25, 0.5, 0.75, 1.0)

# Memos by repr(design): the controller's Jacobians per yaw, and the limits (a check asks
# once per attitude axis, with and without absorbers).
_JACOBIANS: dict[tuple[str, float], tuple[np.ndarray, ...]] = {}
_LIMITS: dict[tuple[str, float, float], float] = {}


def hover_map(design: Design, tau: float, yaw: float = 0.0) -> np.ndarray:
    """The one-period map of the coupled block {x, y, φ, θ} in hover at yaw ``yaw``, lag ``tau``.

    The plant held over T in closed form: with x = T/τ and
    φ_k(x) = Σ_j (−x)^j/(j + k)! (:func:`vdva_design.analysis.delay_margin._phi`), a
    torque w(t) = c + (w₀ − c) e^{−t/τ} integrated k times over T gives
    c T^k/k! + (w₀ − c) T^k φ_k(x); the rates take one integral, the angles two, the
    velocities (through ẍ = −g θ, ÿ = g φ, Eq. 3 at hover) three, the positions four.

    Parameters
    ----------
    design : Design
    tau : float
        Motor time constant τ of every rotor, s (> 0).
    yaw : float
        ψ, rad, at which the vehicle hovers (and its reference ψ*).

    Returns
    -------
    ndarray
        Square: (x, y, φ, θ, ẋ, ẏ, φ̇, θ̇, τ_φ, τ_θ) of the plant (the torques the rotors
        deliver, lagged), then the controller states of x, y, φ, θ (absorbers, command filter).
    """
    Dy, Dxi, By, Axi = _controller_jacobians(design, yaw)
    v = design.vehicle
    T, x = 1.0 / float(design.controller.rate), 1.0 / float(design.controller.rate) / tau
    W = np.array(kinematic_matrix(0.0, yaw).evalf(), dtype=float)
    K = np.linalg.solve(W, np.diag([1.0 / j for j in v.inertia]))[:2, :2]   # ë = W⁻¹J⁻¹τ
    G = np.array([[0.0, -v.g], [v.g, 0.0]])             # (ẍ, ÿ) = G (φ, θ)
    f1, f2, f3, f4 = (_phi(k, x) for k in (1, 2, 3, 4))
    eye, lag = np.eye(2), math.exp(-x)
    P, E, V, R, F = (slice(2 * i, 2 * i + 2) for i in range(5))
    Ad, Bd = np.zeros((10, 10)), np.zeros((10, 2))
    for rows, cols in ((P, P), (E, E), (V, V), (R, R)):
        Ad[rows, cols] = eye
    Ad[P, V], Ad[P, E], Ad[P, R], Ad[P, F] = T * eye, T**2 / 2 * G, T**3 / 6 * G, T**4 * f4 * G @ K
    Ad[V, E], Ad[V, R], Ad[V, F] = T * G, T**2 / 2 * G, T**3 * f3 * G @ K
    Ad[E, R], Ad[E, F] = T * eye, T**2 * f2 * K
    Ad[R, F], Ad[F, F] = T * f1 * K, lag * eye
    Bd[P], Bd[V] = T**4 * (1 / 24 - f4) * G @ K, T**3 * (1 / 6 - f3) * G @ K
    Bd[E], Bd[R], Bd[F] = T**2 * (0.5 - f2) * K, T * (1.0 - f1) * K, (1.0 - lag) * eye
    nxi = Axi.shape[0]
    phi = np.zeros((10 + nxi, 10 + nxi))
    phi[:10, :10] = Ad
    phi[:10, :8] += Bd @ Dy
    phi[:10, 10:] = Bd @ Dxi
    phi[10:, :8] = By
    phi[10:, 10:] = Axi
    return phi


def hover_lag_radius(design: Design, tau: float, yaw: float = 0.0) -> float:
    """Spectral radius of :func:`hover_map` (dimensionless; stable iff < 1)."""
    return float(np.max(np.abs(np.linalg.eigvals(hover_map(design, tau, yaw)))))


def hover_lag_limit(design: Design, *, yaw_max: float | None = None,
                    estimate: float | None = None) -> float:
    """The largest motor time constant, s, for which the coupled hover block stays stable.

    The least over the yaws ψ = (0, ¼, ½, ¾, 1)·``yaw_max`` (the map is even in ψ) of the
    first loss of stability of :func:`hover_lag_radius` < 1: bracketed around
    ``estimate`` by factors of 2, then bisected (relative width 1e-6).

    Parameters
    ----------
    design : Design
    yaw_max : float, optional
        Largest |ψ| the vehicle flies at, rad (default
        :attr:`~vdva_design.analysis.thresholds.Thresholds.lag_yaw_max`; it does not matter
        with ``attitude_model = "rigid-body"``, whose law removes the mixing).
    estimate : float, optional
        Where to start the bracket, s (default 20 ms).

    Returns
    -------
    float
        s; 0 when unstable at every lag tried (down to 1e-3 × ``estimate``), ``inf``
        when stable at 1e3 × it.
    """
    yaw_max = THRESHOLDS.lag_yaw_max if yaw_max is None else float(yaw_max)
    if design.controller.attitude_model != "paper":
        yaw_max = 0.0
    start = 0.02 if not (estimate and math.isfinite(estimate) and estimate > 0) else estimate
    key = (repr(design), abs(yaw_max), start)
    if key in _LIMITS:
        return _LIMITS[key]
    yaws = sorted({abs(yaw_max) * f for f in _YAW_FRACTIONS}, reverse=True)
    best = _limit(design, yaws[0], start)
    for y in yaws[1:]:                  # usually the largest yaw binds: one bisection
        if 0.0 < best < math.inf and hover_lag_radius(design, best, y) < 1.0:
            continue
        best = min(best, _limit(design, y, best if 0.0 < best < math.inf else start))
    if len(_LIMITS) > 256:
        _LIMITS.clear()
    _LIMITS[key] = best
    return best


def _limit(design: Design, yaw: float, start: float) -> float:
    """First loss of stability of the hover block at ``yaw`` near ``start``, s."""
    return first_instability(lambda t: hover_lag_radius(design, t, yaw) < 1.0, start, rel=1e-6)


def controller_block(design: Design) -> list[int]:
    """Indices of the controller states of x, y, φ, θ (absorbers, command filter)."""
    keep = []
    for i, name in enumerate(state_names(design)):
        parts = name.split("_")
        if name.startswith(("sogi", "fll", "obs")):
            # an estimator's states (model/estimating_absorbers.py): at hover the absorber's
            # state is 0, so its frequency has no first-order effect on the loop, and the loop
            # feeds them one way only: the block's poles are the loop's without them (their
            # held entries, eigenvalue 1, would otherwise keep the radius at 1)
            continue
        if name in _FILTER_STATES or not ("z" in parts or "psi" in parts):
            keep.append(i)
    return keep


def _controller_jacobians(design: Design, yaw: float) -> tuple[np.ndarray, ...]:
    """∂out/∂y, ∂out/∂ξ, ∂ξ⁺/∂y, ∂ξ⁺/∂ξ of the law step at hover at yaw ``yaw`` (ψ* = ψ),
    restricted to the coupled block: outputs τ_φ, τ_θ; measurements x, y, φ, θ and their
    rates; the block's controller states. At hover the rest does not enter them, nor they
    the rest (the Jacobian is block-diagonal: ``tests/test_lag_onset.py``)."""
    key = (repr(design), float(yaw))
    if key not in _JACOBIANS:
        if len(_JACOBIANS) > 64:
            _JACOBIANS.clear()
        _JACOBIANS[key] = _restrict(design, full_jacobians(design, yaw))
    return _JACOBIANS[key]


def full_jacobians(design: Design, yaw: float, pitch: float = 0.0) -> tuple[np.ndarray, ...]:
    """∂out/∂y, ∂out/∂ξ, ∂ξ⁺/∂y, ∂ξ⁺/∂ξ of the whole law step at hover at yaw ``yaw``.

    ``out`` = (u, τ_φ, τ_θ, τ_ψ), y the 12 measurements, ξ every controller state; the step is
    :func:`~vdva_design.model.discrete_controller.law_step` (a design with rotor-driven
    absorbers is given the vehicle's rotor speed), linearised by CasADi. ``pitch`` (rad) ≠ 0:
    along the steady flight that holds θ = ``pitch`` (ẍ* = −g tan θ, the command filter at θ,
    Eq. 3: ẍ = −u sin θ/m with u = m g/cos θ), an equilibrium of the step's errors.
    """
    step = law_step(design)
    xi0 = initial_state(design)
    state = state_layout(design)
    if "theta_c" in state.names:
        xi0[state.index("theta_c")] = pitch
    Y, XI = ca.SX.sym("y", 12), ca.SX.sym("xi", xi0.size)
    y0, r0 = np.zeros(12), np.zeros(12)
    y0[5] = r0[9] = yaw
    y0[4], r0[2] = pitch, -design.vehicle.g * math.tan(pitch)
    extra = [design.vehicle.rotor_speed] if len(step.name_in()) > 4 else []
    out, xi_next, _ = step(Y, r0, XI, step_parameters(design), *extra)
    jac = ca.Function("hover_jacobians", [Y, XI],
                      [ca.jacobian(out, Y), ca.jacobian(out, XI),
                       ca.jacobian(xi_next, Y), ca.jacobian(xi_next, XI)])
    return tuple(np.array(m, dtype=float).reshape(m.shape) for m in jac(y0, xi0))


def _restrict(design: Design, jacobians) -> tuple[np.ndarray, ...]:
    Dy, Dxi, By, Axi = jacobians
    xs = controller_block(design)
    return (Dy[np.ix_(_OUT_BLOCK, _Y_BLOCK)], Dxi[np.ix_(_OUT_BLOCK, xs)],
            By[np.ix_(xs, _Y_BLOCK)], Axi[np.ix_(xs, xs)])
