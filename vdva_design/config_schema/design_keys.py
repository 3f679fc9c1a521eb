"""The keys of the design: the top level, ``[vehicle]``, ``[controller]``, ``[axes.AXIS]``.

Their defaults are the paper's design (:func:`vdva_design.design.paper_design`: Table 1,
Eq. 22, the absorbers of Section 4.1), read from its dataclasses, not retyped. Their
ranges are what :func:`vdva_design.validation.validate_design` enforces (through
:func:`vdva_design.validation.check_value`) and the reasons are its docstring's.

Examples
--------
>>> by_path = {k.path: k for k in DESIGN_KEYS}
>>> by_path["vehicle.mass"].default, by_path["vehicle.mass"].range_text()
(0.98, '[0.001, 10000]')
>>> by_path["axes.AXIS.beta0"].default["theta"]       # Eq. 22: ω_n = 50 rad/s
2500.0
"""

from __future__ import annotations

import math
from dataclasses import fields

from vdva_design.config_schema.keys import FREQUENCY_MAX, FREQUENCY_MIN, Key
from vdva_design.design import (
    ABSORBER_SOURCES,
    AXES,
    PRESETS,
    STIFFNESS_LAWS,
    TUNING_METHODS,
    ControllerSettings,
    EstimatorSettings,
    Vehicle,
    paper_design,
)

__all__ = ["DESIGN_KEYS"]

_V, _C, _E = Vehicle(), ControllerSettings(), EstimatorSettings()
_PAPER = paper_design()


def _defaults(obj) -> dict:
    """Field → default of a dataclass instance, tuples as lists (TOML arrays)."""
    return {f.name: list(v) if isinstance(v := getattr(obj, f.name), tuple) else v
            for f in fields(obj)}


_VD, _CD, _ED = _defaults(_V), _defaults(_C), _defaults(_E)
_NATURAL = {a: (w := math.sqrt(_PAPER.axes[a].beta0), _PAPER.axes[a].beta1 / (2.0 * w))
            for a in AXES}                                   # Eq. 22: β0 = ω_n², β1 = 2ζω_n
_ABSORBERS = {a: [{"omega": ab.omega, "mass": ab.mass} for ab in _PAPER.axes[a].absorbers]
              for a in AXES}
_NYQUIST = "< min(π·rate, 1e5) rad/s (below Nyquist)"
_LOOP = "ω_max = min(10·2π·rate, 1e5) rad/s"
_AB = "axes.AXIS.absorbers[]"
_EST = f"{_AB}.estimator"

DESIGN_KEYS: tuple[Key, ...] = (
    Key("name", "string", default=_PAPER.name, low=1, high=200,
        meaning="The design's name, in every artifact."),
    Key("preset", "string", choices=tuple(PRESETS), example="paper",
        meaning="A built-in design the keys not given are taken from (default: the paper's, Section 4.1)."),
    # ------------------------------------------------------------------ [vehicle], Eq. 3, Table 1
    Key("vehicle", "table", meaning="The quadrotor of Eq. 3 (Table 1)."),
    Key("vehicle.mass", "float", "kg", _VD["mass"], 1e-3, 1e4,
        meaning="Total mass m: 1 g micro drone .. 10 t."),
    Key("vehicle.inertia", "float[3]", "kg·m²", _VD["inertia"], 1e-9, 1e3,
        meaning="Diagonal body inertia [Jx, Jy, Jz]."),
    Key("vehicle.arm_length", "float", "m", _VD["arm_length"], 1e-3, 100.0,
        meaning="Distance l from the centre of mass to a rotor axis (Eq. 1)."),
    Key("vehicle.g", "float", "m/s²", _VD["g"], 1e-2, 100.0,
        meaning="Gravitational acceleration: comets .. beyond Jupiter."),
    Key("vehicle.rotor_inertia", "float", "kg·m²", _VD["rotor_inertia"], 0.0, bound="≤ Jz",
        meaning="J_r of Eq. 3's gyroscopic term (0 disables it; the rotors are part of Jz)."),
    Key("vehicle.rotor_speed", "float", "rad/s", _VD["rotor_speed"], -1e5, 1e5,
        meaning="Ω_n, the residual rotor speed of Eq. 3's gyroscopic term (the paper gives none)."),
    Key("vehicle.drag_coefficient", "float", "m", _VD["drag_coefficient"], 1e-6, 10.0,
        meaning="Ratio d of rotor drag torque to thrust (Eq. 1), for the rotor mixer."),
    Key("vehicle.max_rotor_force", "float", "N", _VD["max_rotor_force"], 0.0, 1e7, low_open=True,
        inf_ok=True, bound="4 × it > m·g", meaning="Per-rotor thrust limit (inf: none)."),
    Key("vehicle.motor_time_constant", "float", "s", _VD["motor_time_constant"], 0.0, 1.0,
        meaning="τ_m of the rotors' first-order lag (0: not stated, ideal actuators as in Eq. 3)."),
    # ------------------------------------------------------------------ [controller]
    Key("controller", "table", meaning="How the discrete-time controller of Eqs. 13–16 runs."),
    Key("controller.rate", "float", "Hz", _CD["rate"], 1.0, 1e6,
        meaning="Rate of the discrete-time controller."),
    Key("controller.precision", "string", default=_CD["precision"], choices=("float", "double"),
        meaning="The C type of the generated code."),
    Key("controller.attitude_reference", "string", default=_CD["attitude_reference"],
        choices=("filter", "none"),
        meaning="How Eq. 13's φ̇*, φ̈*, θ̇*, θ̈* are obtained: a command filter, or none (zero)."),
    Key("controller.filter_omega", "float", "rad/s", _CD["filter_omega"], FREQUENCY_MIN, FREQUENCY_MAX,
        high_open=True, bound=_NYQUIST, meaning="Natural frequency of the command filter."),
    Key("controller.filter_zeta", "float", "", _CD["filter_zeta"], 1e-2, 100.0,
        meaning="Damping ratio of the command filter."),
    Key("controller.tilt_limit", "float", "rad", _CD["tilt_limit"], 1e-2, 1.5,
        meaning="Largest |φ|, |θ| commanded (keeps cos φ cos θ ≥ 0.005 before Eq. 13's division)."),
    Key("controller.max_thrust", "float", "N", _CD["max_thrust"], 0.0, 1e7, low_open=True,
        bound="> m·g", meaning="Saturation of the total thrust u (hover must be possible)."),
    Key("controller.max_torque", "float[3]", "N·m", _CD["max_torque"], 1e-9, 1e6,
        meaning="Saturation of |τ_φ|, |τ_θ|, |τ_ψ|."),
    Key("controller.attitude_model", "string", default=_CD["attitude_model"],
        choices=("paper", "rigid-body"),
        meaning="The rotational dynamics Eq. 13's torques invert: Eq. 3's rows, or the exact rigid body."),
    # ------------------------------------------------------------------ [axes.AXIS], Eqs. 14, 22
    Key("axes", "table", meaning="One table per axis x, y, z, phi, theta, psi (an axis not given "
        "keeps the base design's loop)."),
    Key("axes.AXIS", "table", meaning="The PD-like gains (Eq. 14) and absorbers of one axis."),
    Key("axes.AXIS.beta0", "float", "N/m", {a: _PAPER.axes[a].beta0 for a in AXES}, 0.0,
        low_open=True, angle_unit="N·m/rad", bound=f"√(β0/M) in 1e-3..ω_max, {_LOOP}",
        meaning="Proportional gain β0 (Eq. 22: ω_n²; M is the axis' m or J)."),
    Key("axes.AXIS.beta1", "float", "N·s/m", {a: _PAPER.axes[a].beta1 for a in AXES}, 0.0,
        low_open=True, angle_unit="N·m·s/rad", bound="β1/M in 1e-3..ω_max",
        meaning="Derivative gain β1 (Eq. 22: 2ζω_n)."),
    Key("axes.AXIS.omega_n", "float", "rad/s", None, 0.0, 1e8, low_open=True,
        example={a: w for a, (w, _) in _NATURAL.items()},
        meaning="Instead of beta0 and beta1, with zeta: Eq. 22's ω_n (β0 = ω_n², unscaled)."),
    Key("axes.AXIS.zeta", "float", "", None, 0.0, 1e3, low_open=True,
        example={a: z for a, (_, z) in _NATURAL.items()},
        meaning="With omega_n: Eq. 22's ζ (β1 = 2ζω_n, unscaled)."),
    # at most 4 absorbers: the symbolic loop of N = 6 takes minutes
    Key("axes.AXIS.absorbers", "table[]", default=_ABSORBERS, max_items=4,
        meaning="The virtual absorbers of the axis (Eq. 14; none: the PD loop)."),
    Key(f"{_AB}.omega", "float", "rad/s", None, FREQUENCY_MIN, FREQUENCY_MAX, high_open=True,
        required=True, example={a: v[0]["omega"] for a, v in _ABSORBERS.items()},
        bound=f"{_NYQUIST}; distinct by ≥ 0.1 % on one axis",
        meaning="Tuning frequency Ω = √(k_a/m_a) (Eq. 6); a moving absorber's nominal one."),
    Key(f"{_AB}.mass", "float", "kg", None, 0.0, low_open=True, angle_unit="kg·m²",
        example={a: v[0]["mass"] for a, v in _ABSORBERS.items()},
        bound="1e-12..1e6 × M; √(k_a/M) ≤ ω_max",
        meaning="Virtual mass m_a (the paper: M/2); required with [tuning] method = \"paper\", "
                "else the tuner chooses it."),
    Key(f"{_AB}.source", "string", default="fixed", choices=ABSORBER_SOURCES,
        meaning="Where Ω comes from: fixed, a harmonic of the rotor speed, or an online estimate."),
    Key(f"{_AB}.harmonic", "float", "", None, 0.0, 64.0, low_open=True, example=1.0,
        bound='source = "rotor" only (required there)',
        meaning="k of Ω_k = k × the measured rotor speed (1: imbalance, 2: blade pass)."),
    Key(f"{_AB}.omega_min", "float", "rad/s", None, FREQUENCY_MIN, example=4.0,
        bound="≤ omega; moving only (required there)",
        meaning="Lower end of a moving absorber's declared frequency range (Ω_k is clamped to it)."),
    Key(f"{_AB}.omega_max", "float", "rad/s", None, FREQUENCY_MIN, example=6.0,
        bound="omega ≤ it ≤ ½·π·rate; > omega_min when estimated; moving only (required there)",
        meaning="Upper end of that range (at least four samples per period)."),
    Key(f"{_AB}.stiffness_law", "string", default=STIFFNESS_LAWS[0], choices=STIFFNESS_LAWS,
        bound="moving only",
        meaning="How a moving absorber's k_a follows Ω_k: m_a constant, or k_a constant."),
    Key(_EST, "table", bound='source = "estimate" only',
        meaning="The SOGI-FLL frequency estimator of an estimated absorber (absent: the defaults)."),
    Key(f"{_EST}.gain", "float", "1/s", _ED["gain"], 0.0, low_open=True, example=2.0,
        bound="≤ k·omega_min/2",
        meaning="Γ, the frequency loop's rate near lock (absent: 10 1/s, or that bound when lower)."),
    Key(f"{_EST}.k", "float", "", _ED["k"], 0.0, 2.0, low_open=True, high_open=True, example=1.0,
        meaning="SOGI damping (bandwidth k ω'; absent: the narrowest the rate allows, ≤ √2)."),
    Key(f"{_EST}.amplitude_min", "float", "N or N·m", _ED["amplitude_min"], 1e-15, 1e6,
        high_open=True, meaning="Below this force amplitude the estimate is held and flagged."),
    Key(f"{_EST}.lock_threshold", "float", "", _ED["lock_threshold"], 0.0, 1.0, low_open=True,
        high_open=True, meaning="Locked while the filtered |v − v'|/amplitude is below it."),
    Key(f"{_EST}.lock_time", "float", "s", _ED["lock_time"], 0.0, 1e4, high_open=True,
        bound="≥ the controller period",
        meaning="Time constant of the lock and amplitude filters."),
    Key(f"{_EST}.loss_ratio", "float", "", _ED["loss_ratio"], 0.0, 1.0, low_open=True,
        high_open=True, example=0.2,
        meaning="A residual above this fraction of the amplitude freezes ω' (absent: twice a 20 %/s "
                "ramp's, ≥ 0.1)."),
    Key(f"{_EST}.hold_periods", "float", "periods", _ED["hold_periods"], 0.0, 1e4, low_open=True,
        high_open=True, meaning="How long ω' stays frozen after such a residual, periods 2π/ω'."),
    Key("tuning", "table", meaning="How the gains and absorbers are chosen (vdva design --method)."),
    Key("tuning.method", "string", default=_PAPER.tuning, choices=TUNING_METHODS,
        meaning="paper: the gains as given (Eq. 22); place: pole placement; optimal: the "
                "constrained search."),
)
