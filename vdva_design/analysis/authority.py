"""The actuators' authority against a scenario's disturbances: what no controller can hold.

A harmonic disturbance of amplitude A (N or N·m) is held only if the actuators can push back
with A. At hover thrust u = m g every rotor gives f_h = m g / 4 and Eq. 1's rotor forces may
move within [0, F_max] (``vehicle.max_rotor_force``), so each swings by at most
s = min(f_h, F_max − f_h) either way. Eq. 1 then bounds each channel (its authority), and
the controller's own limits (``max_thrust``, ``max_torque``, ``tilt_limit``) bound it too:

=========== ================================================================ ===========
axis        authority at hover thrust                                        Eq.
=========== ================================================================ ===========
ψ (yaw)     c · 4 s = c · min(m g, 4 F_max − m g), c the drag ratio           Eq. 1, τ_ψ
φ, θ (tilt) l · 2 s = l · min(m g / 2, 2 F_max − m g / 2), l the arm          Eq. 1, τ_φ, τ_θ
z (thrust)  min(m g, min(u_max, 4 F_max) − m g)                               Eq. 13, u
x, y        min(m g tan(tilt limit), √(u_max² − (m g)²)): the tilted thrust   Eqs. 15–16
=========== ================================================================ ===========

Each is also capped by the controller's torque limit on that axis. A disturbance above its
authority is one no controller holds: a run on a plant whose rotors cannot push back (the
rigid body: a rotor gives no negative force) fails for that reason, not for the design's.
Several disturbances within their own authority can still add up on one rotor:
:attr:`AuthorityCheck.combined` is the largest rotor's demand when every disturbance peaks
together (incommensurate frequencies come as close to that as one waits), over s.

Examples
--------
>>> from vdva_design.design import paper_design
>>> from vdva_design.scenarios.parse import get_scenario
>>> a = authority_check(paper_design(), get_scenario("paper-1-disturbed"))
>>> e = a.entry("psi")
>>> round(e.authority, 3), round(e.ratio, 1), e.holdable
(0.154, 6.5, False)
>>> a.entry("phi").holdable, len(a.expected_failures())
(True, 1)
>>> round(yaw_authority(paper_design()), 4)
0.1538
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from vdva_design.design import Design
from vdva_design.scenarios.scenario import Disturbance, Scenario

__all__ = ["AUTHORITY_FRACTION", "Authority", "AuthorityCheck", "authority_check",
           "axis_authority", "within_authority", "yaw_authority"]

#: A disturbance beyond its authority is scaled to this fraction of it (:func:`within_authority`).
AUTHORITY_FRACTION = 1.0 / 3.0

_KIND = {"x": "force f_x", "y": "force f_y", "z": "force f_z", "phi": "roll torque τ_φd",
         "theta": "pitch torque τ_θd", "psi": "yaw torque τ_ψd"}
_UNIT = {"x": "N", "y": "N", "z": "N", "phi": "N·m", "theta": "N·m", "psi": "N·m"}
_NAME = {"x": "x", "y": "y", "z": "thrust", "phi": "roll", "theta": "pitch", "psi": "yaw"}


def _n(x: float, digits: int = 3) -> str:
    if math.isinf(x):
        return "∞"
    return f"{x:.{digits}g}".replace("-", "−")


def _swing(design: Design) -> tuple[float, float]:
    """(f_h, s): the hover rotor force m g / 4 and its swing min(f_h, F_max − f_h), N."""
    v = design.vehicle
    f_h = v.mass * v.g / 4.0
    return f_h, max(0.0, min(f_h, v.max_rotor_force - f_h))


def axis_authority(design: Design, axis: str) -> tuple[float, str]:
    """The largest amplitude the actuators hold on ``axis`` at hover thrust, and what bounds it.

    Returns
    -------
    (float, str)
        N (x, y, z) or N·m (φ, θ, ψ); the limit that binds, as a phrase.
    """
    v, c = design.vehicle, design.controller
    mg = v.mass * v.g
    f_h, s = _swing(design)
    u_max = min(c.max_thrust, 4.0 * v.max_rotor_force)
    if axis in ("x", "y"):
        return min((mg * math.tan(c.tilt_limit), f"m g tan(tilt limit {c.tilt_limit:g} rad)"),
                   (math.sqrt(max(u_max**2 - mg**2, 0.0)), f"√(u_max² − (m g)²), u_max = {_n(u_max)} N"))
    if axis == "z":
        return min((mg, "m g (u ≥ 0)"), (u_max - mg, f"u_max − m g, u_max = {_n(u_max)} N"))
    k = ("phi", "theta", "psi").index(axis)
    rotors = ((v.arm_length * 2.0 * s, f"arm × rotor-force range (l · 2 · {_n(s)} N)") if k < 2 else
              (v.drag_coefficient * 4.0 * s,
               "drag ratio × m g" if s == f_h else f"drag ratio × 4 · {_n(s)} N"))
    return min(rotors, (c.max_torque[k], "the controller's torque limit"))


def yaw_authority(design: Design) -> float:
    """The largest |τ_ψ| the rotors give at hover thrust, N·m: drag ratio × m g.

    Eq. 1 with no roll or pitch torque gives F_i = u/4 ± τ_ψ/(4 c) (c the drag ratio, m), so
    every rotor force is ≥ 0 iff |τ_ψ| ≤ c u, and u = m g at hover (≤ F_max: c (4 F_max − m g)).
    """
    _f_h, s = _swing(design)
    return float(design.vehicle.drag_coefficient * 4.0 * s)


@dataclass(frozen=True)
class Authority:
    """One disturbance against the actuators' authority on its axis.

    Attributes
    ----------
    index : int
        Its position in the scenario's ``disturbances``.
    disturbance : Disturbance
    amplitude : float
        |A|, N or N·m.
    authority : float
        What the actuators hold on that axis at hover thrust, same unit.
    ratio : float
        amplitude / authority (> 1: no controller holds it), dimensionless.
    limit : str
        What bounds the authority.
    """

    index: int
    disturbance: Disturbance
    amplitude: float
    authority: float
    ratio: float
    limit: str

    @property
    def holdable(self) -> bool:
        """True iff the amplitude is within the authority."""
        return self.ratio <= 1.0

    @property
    def reason(self) -> str:
        """One line on why no controller can hold it ("" when it is holdable)."""
        if self.holdable:
            return ""
        d, axis = self.disturbance, self.disturbance.axis
        unit = _UNIT[axis]
        if axis == "psi" and self.limit == "drag ratio × m g":     # the comparison's sentence
            return (f"The scenario's yaw torque disturbance, {_n(self.amplitude)} N·m, is "
                    f"{_n(self.ratio)} times the rotors' yaw authority at hover thrust (drag ratio "
                    f"× m g = {_n(self.authority)} N·m with every rotor force ≥ 0): no controller "
                    "can hold the yaw on a plant whose rotors cannot push back.")
        return (f"The scenario's {_KIND[axis]} disturbance, {_n(self.amplitude)} {unit} at "
                f"{_n(d.omega)} rad/s, is {_n(self.ratio)} times the {_NAME[axis]} authority at "
                f"hover thrust ({self.limit} = {_n(self.authority)} {unit}): no controller can "
                f"hold {axis} with actuators that cannot push back that hard.")

    def describe(self) -> str:
        """The disturbance in words: ``τ_φd = 0.3 sin(100 t) N·m from 5 s (0.25 of its authority)``."""
        d = self.disturbance
        symbol = _KIND[d.axis].split()[-1]
        return (f"{symbol} = {_n(d.amplitude)} sin({_n(d.omega)} t) {_UNIT[d.axis]} from "
                f"{_n(d.start)} s ({_n(self.ratio, 2)} of the {_NAME[d.axis]} authority)")


@dataclass(frozen=True)
class AuthorityCheck:
    """Every disturbance of one scenario against the actuators' authority.

    Attributes
    ----------
    scenario : str
    entries : tuple of Authority
        One per disturbance, in the scenario's order.
    combined : float
        The largest rotor's swing Eq. 1 asks for when every torque and thrust disturbance
        peaks together, over the swing s the rotors have at hover; dimensionless (> 1: they
        may clip a rotor together though each alone is within its authority).
    """

    scenario: str
    entries: tuple[Authority, ...]
    combined: float

    @property
    def holdable(self) -> bool:
        """True iff every disturbance is within its authority."""
        return all(e.holdable for e in self.entries)

    def entry(self, axis: str) -> Authority | None:
        """The entry of the largest disturbance on ``axis`` (None without one)."""
        on = [e for e in self.entries if e.disturbance.axis == axis]
        return max(on, key=lambda e: e.ratio) if on else None

    def beyond(self) -> list[Authority]:
        """The disturbances no controller can hold."""
        return [e for e in self.entries if not e.holdable]

    def expected_failures(self) -> list[str]:
        """One line per disturbance beyond its authority: an expected failure, with its reason."""
        return [f"scenario {self.scenario}: {e.reason}" for e in self.beyond()]

    def warnings(self) -> list[str]:
        """A line when the disturbances, each within its authority, may clip a rotor together."""
        if not self.holdable or self.combined <= 1.0:
            return []
        return [f"scenario {self.scenario}: its disturbances, each within its authority, ask a "
                f"rotor for {_n(self.combined, 2)} times its swing at hover when they peak together "
                "(Eq. 1): a rotor may clip"]


def authority_check(design: Design, scenario: Scenario) -> AuthorityCheck:
    """Check each disturbance of ``scenario`` against ``design``'s actuators (module notes)."""
    entries = []
    for k, d in enumerate(scenario.disturbances):
        have, limit = axis_authority(design, d.axis)
        need = abs(float(d.amplitude))
        ratio = need / have if have > 0 else (math.inf if need > 0 else 0.0)
        entries.append(Authority(index=k, disturbance=d, amplitude=need, authority=float(have),
                                 ratio=float(ratio), limit=limit))
    return AuthorityCheck(scenario=scenario.name, entries=tuple(entries),
                          combined=_combined(design, scenario.disturbances))


def _combined(design: Design, disturbances) -> float:
    """max over rotors of Σ |∂F_i/∂w_j| A_j (Eq. 1's inverse), over the swing s; x, y excluded."""
    v = design.vehicle
    _f_h, s = _swing(design)
    # Eq. 1 inverted: F_i = u/4 ∓ τ_θ/(2l) or ± τ_φ/(2l), ∓ τ_ψ/(4c) (rotors 1, 3 against 2, 4)
    gain = {"z": 0.25, "phi": 0.5 / v.arm_length, "theta": 0.5 / v.arm_length,
            "psi": 0.25 / v.drag_coefficient}
    acts = {"z": (1, 1, 1, 1), "phi": (0, 1, 0, 1), "theta": (1, 0, 1, 0), "psi": (1, 1, 1, 1)}
    demand = [sum(gain[d.axis] * abs(d.amplitude) * acts[d.axis][i]
                  for d in disturbances if d.axis in gain) for i in range(4)]
    peak = max(demand, default=0.0)
    return float(peak / s) if s > 0 else (math.inf if peak > 0 else 0.0)


def within_authority(design: Design, scenario: Scenario,
                     fraction: float = AUTHORITY_FRACTION) -> Scenario | None:
    """``scenario`` with each disturbance beyond its authority scaled to ``fraction`` of it
    (its name kept, the change said in its description); None when every one is within.

    What is left tests the design; what was cut is an expected failure
    (:meth:`AuthorityCheck.expected_failures`).
    """
    check = authority_check(design, scenario)
    if check.holdable:
        return None
    cut = {e.index: e for e in check.beyond()}
    dist = tuple(replace(d, amplitude=math.copysign(fraction * cut[k].authority, d.amplitude))
                 if k in cut else d for k, d in enumerate(scenario.disturbances))
    what = "; ".join(f"{_KIND[e.disturbance.axis]} scaled to {fraction * e.authority:.3g} "
                     f"{_UNIT[e.disturbance.axis]}, {fraction:.2g} of its authority"
                     for e in cut.values())
    return replace(scenario, disturbances=dist,
                   description=f"{scenario.description}; {what}")
