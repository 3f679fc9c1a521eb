"""The options of :func:`vdva_design.tuning.tune.tune` and the ``[tuning]`` table of a config.

Everything a user can get wrong is checked here, before any algorithm runs, and
raised as a :class:`~vdva_design.design.ConfigError` that names the field: unknown
methods and keys, non-positive bounds, right-half-plane or super-Nyquist poles,
pole sets that are not conjugate-closed or not 2N + 2 long.

Examples
--------
>>> from vdva_design.design import paper_design
>>> round(default_bounds(paper_design(), "psi").beta1_max, 4)     # J_z·2π·1000/10
15.5521
>>> tuning_options({"method": "optimal", "bounds": {"psi": {"beta0_min": 1600.0}}})
{'method': 'optimal', 'bounds': {'psi': {'beta0_min': 1600.0}}}
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np

from vdva_design.config import reject_unknown_keys
from vdva_design.config_schema.schema import schema_key
from vdva_design.design import AXES, ConfigError, Design
from vdva_design.validation import FREQUENCY_MIN, MAX_ABSORBERS, frequency_limits

__all__ = ["BOUND_KEYS", "EFFORT_RANGE", "METHODS", "SEED_MAX", "SEPARATION_RANGE", "STARTS_MAX",
           "ZETA_RANGE", "AxisBounds", "default_bounds", "spec_poles", "tuning_options",
           "validate_options", "validate_requests"]

#: Tuning methods by name.
METHODS = ("paper", "place", "optimal")

#: Bounds of the ``optimal`` method.
BOUND_KEYS = ("beta0_min", "beta1_max", "effort_max", "damping_min")

#: Ranges of the ``[tuning]`` options (see :func:`tuning_options`), as the schema declares them.
STARTS_MAX = int(schema_key("tuning.starts").high)
SEED_MAX = int(schema_key("tuning.seed").high)


def _bounds(path: str) -> tuple[float, float]:
    key = schema_key(path)
    return key.low, key.high


EFFORT_RANGE = _bounds("tuning.bounds.effort_max")        # N or N·m
ZETA_RANGE = _bounds("tuning.place.AXIS.zeta")
SEPARATION_RANGE = _bounds("tuning.place.AXIS.separation")


@dataclass(frozen=True)
class AxisBounds:
    """Bounds of the ``optimal`` method on one axis.

    Attributes
    ----------
    beta0_min : float or None
        Floor on β0, N/m or N·m/rad (static stiffness: a constant force F leaves
        an error F/β0). None: β0 > 0 only.
    beta1_max : float or None
        Ceiling on β1, N·s/m or N·m·s/rad.
    effort_max : float or None
        Ceiling on the peak |v| in the paper's disturbed hover, N or N·m.
    damping_min : float or None
        Floor on the smallest damping ratio of the closed-loop poles.
    """

    beta0_min: float | None = None
    beta1_max: float | None = None
    effort_max: float | None = None
    damping_min: float | None = None

    def as_dict(self) -> dict[str, float]:
        """The bounds that are set (TOML/JSON-ready)."""
        return {k: getattr(self, k) for k in BOUND_KEYS if getattr(self, k) is not None}


def default_bounds(design: Design, axis: str) -> AxisBounds:
    """Default bounds of ``axis``: β1 ≤ M·(2π·rate)/10, nothing else (see module notes)."""
    M = design.vehicle.axis_inertia(axis)
    return AxisBounds(beta1_max=M * 2.0 * math.pi * design.controller.rate / 10.0)


def spec_poles(omega_n: float, zeta: float, n_absorbers: int, separation: float = 1.0):
    """Poles of a spec: the dominant pair (ω_n, ζ) and N more pairs at separation·ω_n.

    ``separation = 1`` repeats the pair N + 1 times; with ω_n = Ω, ζ = 1 and N = 1
    that is the quadruple pole at −Ω (the decay ceiling).

    >>> spec_poles(5.0, 1.0, 1)
    (np.complex128(-5+0j), np.complex128(-5+0j), np.complex128(-5+0j), np.complex128(-5+0j))
    """
    def pair(w):
        if zeta < 1.0:
            d = w * math.sqrt(1.0 - zeta**2)
            return [complex(-zeta * w, d), complex(-zeta * w, -d)]
        d = w * math.sqrt(zeta**2 - 1.0)
        return [complex(-zeta * w + d), complex(-zeta * w - d)]

    poles = pair(omega_n)
    for _ in range(n_absorbers):
        poles += pair(separation * omega_n)
    return tuple(np.complex128(p) for p in poles)


def tuning_options(table: Mapping | None) -> dict:
    """Keyword arguments for :func:`tune` from a config's ``[tuning]`` table.

    The table::

        [tuning]
        method = "optimal"          # paper | place | optimal
        damping_weight = 0.0        # optimal: objective (1 − w)·α/α_ref + w·ζ_min
        starts = 16                 # optimal: multi-start points (seeded)
        seed = 0
        [tuning.bounds]             # optimal, every axis …
        beta1_max = 50.0
        [tuning.bounds.psi]         # … or one axis
        beta0_min = 1600.0
        [tuning.place.x]            # place: poles as [re, im] pairs …
        poles = [[-4, 0], [-5, 0], [-6, 1], [-6, -1]]
        [tuning.place.z]            # … or a spec
        omega_n = 20.0
        zeta = 1.0
        separation = 1.0

    Allowed values (M is the axis' m or J, ω_max = min(10·2π·rate, 1e5) rad/s as in
    :func:`~vdva_design.validation.frequency_limits`):

    ==============================  ==============================================
    option                          allowed
    ==============================  ==============================================
    method                          "paper", "place" or "optimal"
    damping_weight                  0 ≤ w < 1
    starts                          integer 1..256
    seed                            integer 0..2⁶³ − 1
    bounds.beta0_min                √(β0_min/M) in 1e-3 .. ω_max rad/s
    bounds.beta1_max                β1_max/M in 1e-3 .. ω_max rad/s
    bounds.effort_max               1e-9 .. 1e9 N (N·m on angle axes)
    bounds.damping_min              0 < ζ_min ≤ 1
    place.A.poles                   2N + 2 poles, conjugate-closed,
                                    −Re p ≥ 1e-3 1/s, |p| < min(π·rate, 1e5)
    place.A.omega_n                 1e-3 rad/s .. < min(π·rate, 1e5)
    place.A.zeta                    0.01 .. 100
    place.A.separation              1e-3 .. 1e3, every pole below π·rate
    ==============================  ==============================================

    Raises
    ------
    ConfigError
        On unknown keys or values out of range, naming the field.
    """
    if table is None:
        return {}
    if not isinstance(table, Mapping):
        raise ConfigError("tuning", "must be a table")
    allowed = {"method", "damping_weight", "starts", "seed", "bounds", "place"}
    reject_unknown_keys(table, allowed, "tuning")
    out: dict = {}
    if "method" in table:
        out["method"] = table["method"]
    for key in ("damping_weight", "starts", "seed", "bounds"):
        if key in table:
            out[key] = table[key]
    if "place" in table:
        place = table["place"]
        if not isinstance(place, Mapping):
            raise ConfigError("tuning.place", "must be a table of axes")
        poles, spec = {}, {}
        for axis, req in place.items():
            where = f"tuning.place.{axis}"
            if axis not in AXES:
                raise ConfigError(where, f"unknown axis; allowed: {', '.join(AXES)}")
            if not isinstance(req, Mapping):
                raise ConfigError(where, "must be a table with poles, or omega_n and zeta")
            reject_unknown_keys(req, {"poles", "omega_n", "zeta", "separation"}, where)
            if "poles" in req:
                if set(req) - {"poles"}:
                    raise ConfigError(where, "give either poles or omega_n and zeta, not both")
                poles[axis] = _pole_list(req["poles"], f"{where}.poles")
            else:
                for key in ("omega_n", "zeta"):
                    if key not in req:
                        raise ConfigError(f"{where}.{key}", "is required (or give poles)")
                spec[axis] = (req["omega_n"], req["zeta"], req.get("separation", 1.0))
        out["poles"], out["spec"] = poles, spec
    return out


# --------------------------------------------------------------------------- validation

def _number(value, where: str, *, low: float = 0.0, high: float | None = None,
            integer: bool = False, unit: str = "") -> float:
    """``value`` as a float if it is a finite number with low < value < high (``high`` open)."""
    if isinstance(value, bool) or not isinstance(value, int | float) or (
            integer and not isinstance(value, int)):
        kind = "an integer" if integer else "a number"
        raise ConfigError(where, f"must be {kind}, got {value!r}")
    value = float(value)
    u = unit and " " + unit
    if not math.isfinite(value) or value <= low:
        raise ConfigError(where, f"must be finite and > {low:g}{u}, got {value!r}")
    if high is not None and value >= high:
        raise ConfigError(where, f"must be < {high:g}{u}, got {value:g}")
    return value


def _in_range(value, where: str, bounds: tuple[float, float], unit: str = "") -> float:
    """``value`` as a float if it is a finite number in the closed range ``bounds``."""
    value = _number(value, where, low=-math.inf)
    if not bounds[0] <= value <= bounds[1]:
        raise ConfigError(where, f"must be in {bounds[0]:g}..{bounds[1]:g}"
                          f"{unit and ' ' + unit}, got {value:g}")
    return value


def _pole_list(raw, where: str) -> list[complex]:
    if not isinstance(raw, Sequence) or isinstance(raw, str):
        raise ConfigError(where, "must be a list of poles ([re, im] pairs or numbers)")
    if len(raw) > 2 * MAX_ABSORBERS + 2:
        raise ConfigError(where, f"at most {2 * MAX_ABSORBERS + 2} poles ({MAX_ABSORBERS} "
                          f"absorbers), got {len(raw)}")
    out = []
    for k, p in enumerate(raw):
        if isinstance(p, Sequence) and not isinstance(p, str) and len(p) == 2:
            re_, im_ = (_real(x, f"{where}[{k}]") for x in p)
            out.append(complex(re_, im_))
        elif isinstance(p, complex | np.complexfloating):
            p = complex(p)
            if not (math.isfinite(p.real) and math.isfinite(p.imag)):
                raise ConfigError(f"{where}[{k}]", f"must be finite, got {p!r}")
            out.append(p)
        else:
            out.append(complex(_real(p, f"{where}[{k}]"), 0.0))
    return out


def _real(x, where: str) -> float:
    if isinstance(x, bool) or not isinstance(x, int | float | np.floating | np.integer) or \
            not math.isfinite(x):
        raise ConfigError(where, f"must be a finite number or [re, im] pair, got {x!r}")
    return float(x)


def validate_options(design, method, bounds, damping_weight, starts, seed):
    """Check the options of :func:`~vdva_design.tuning.tune.tune`; return them resolved.

    Returns
    -------
    bounds : dict
        Axis → :class:`AxisBounds`, the user's merged over :func:`default_bounds`.
    damping_weight : float
    starts, seed : int
    """
    if not isinstance(method, str) or method not in METHODS:
        raise ConfigError("method", f"unknown method {method!r}; allowed: {', '.join(METHODS)}")
    if isinstance(damping_weight, bool) or not isinstance(damping_weight, int | float) or not (
            0.0 <= damping_weight < 1.0):
        raise ConfigError("tuning.damping_weight", f"must be in [0, 1), got {damping_weight!r}")
    weight = float(damping_weight)
    starts = int(_number(starts, "tuning.starts", integer=True, high=STARTS_MAX + 1))
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= SEED_MAX:
        raise ConfigError("tuning.seed", f"must be an integer in 0..2^63 − 1, got {seed!r}")
    if bounds is not None and not isinstance(bounds, Mapping):
        raise ConfigError("tuning.bounds", "must be a table of bounds and/or axes")
    bounds = dict(bounds or {})
    common, per_axis = {}, {a: {} for a in AXES}
    for key, value in bounds.items():
        if key in AXES:
            if not isinstance(value, Mapping):
                raise ConfigError(f"tuning.bounds.{key}", "must be a table of bounds")
            for k2, v2 in value.items():
                if k2 not in BOUND_KEYS:
                    raise ConfigError(f"tuning.bounds.{key}.{k2}",
                                      f"unknown bound; allowed: {', '.join(BOUND_KEYS)}")
                per_axis[key][k2] = (v2, f"tuning.bounds.{key}.{k2}")
        elif key in BOUND_KEYS:
            common[key] = (value, f"tuning.bounds.{key}")
        else:
            raise ConfigError(f"tuning.bounds.{key}",
                              f"unknown bound or axis; allowed: {', '.join(BOUND_KEYS + AXES)}")
    for key, (value, where) in common.items():          # the common bounds first, by name
        _bound(key, value, where)
    resolved = {}
    for a in AXES:
        given = {**common, **per_axis[a]}
        checked = {k: _bound(k, v, where, design, a) for k, (v, where) in given.items()}
        resolved[a] = replace(default_bounds(design, a), **checked)
    return resolved, weight, starts, seed


def _bound(key: str, value, where: str, design: Design | None = None,
           axis: str | None = None) -> float:
    """One bound, checked for type and sign, and for magnitude on ``axis`` of ``design``."""
    high = 1.0 + 1e-12 if key == "damping_min" else None
    value = _number(value, where, high=high)
    if key == "effort_max":
        return _in_range(value, where, EFFORT_RANGE, "N or N·m")
    if design is None or key == "damping_min":
        return value
    M = design.vehicle.axis_inertia(axis)
    omega_max, _ = frequency_limits(design.controller.rate)
    omega, what = ((math.sqrt(value / M), "√(beta0_min/M)") if key == "beta0_min"
                   else (value / M, "beta1_max/M"))
    if not FREQUENCY_MIN <= omega <= omega_max:
        raise ConfigError(where, f"gives {what} = {omega:g} rad/s on axis {axis} (M = {M:g}); it "
                          f"must be in {FREQUENCY_MIN:g}..{omega_max:g} rad/s, the range "
                          "validate_design allows for the gains")
    return value


def validate_requests(design: Design, poles: Mapping, spec: Mapping) -> dict[str, tuple]:
    """Check the ``place`` requests; return axis → (poles, spec or None).

    Axes with neither poles nor a spec get (Ω_1, ζ = 1), or ω_n = √(β0/M)
    without absorbers.
    """
    _, nyquist = frequency_limits(design.controller.rate)   # π·rate, at most 1e5 rad/s
    for what, req in (("poles", poles), ("spec", spec)):
        if not isinstance(req, Mapping):
            raise ConfigError(f"tuning.place ({what})", "must be a mapping axis → request")
    for axis in list(poles) + list(spec):
        if axis not in AXES:
            raise ConfigError(f"tuning.place.{axis}", f"unknown axis; allowed: {', '.join(AXES)}")
    out = {}
    for axis in AXES:
        n = len(design.axes[axis].absorbers)
        where = f"tuning.place.{axis}"
        if axis in poles:
            raw = poles[axis]
            raw = raw.tolist() if isinstance(raw, np.ndarray) else raw
            req = _pole_list(raw, f"{where}.poles")
            if len(req) != 2 * n + 2:
                raise ConfigError(f"{where}.poles", f"needs {2 * n + 2} poles for {n} absorber(s) "
                                  f"on axis {axis}, got {len(req)}")
            for k, p in enumerate(req):
                if not p.real < 0:
                    raise ConfigError(f"{where}.poles[{k}]", f"{p:g} is not in the open left "
                                      "half-plane: only stable poles can be placed")
                if -p.real < FREQUENCY_MIN:
                    raise ConfigError(f"{where}.poles[{k}]", f"{p:g} decays at {-p.real:g} 1/s: "
                                      f"place poles with −Re p ≥ {FREQUENCY_MIN:g} 1/s")
                if abs(p) >= nyquist:
                    raise ConfigError(f"{where}.poles[{k}]", f"|{p:g}| = {abs(p):g} rad/s is at "
                                      f"or above {nyquist:g} rad/s (the controller's Nyquist "
                                      "frequency π·rate, at most 1e5 rad/s)")
            _check_conjugates(req, f"{where}.poles")
            out[axis] = (tuple(req), None)
        else:
            if axis in spec:
                item = spec[axis]
                if not isinstance(item, Sequence) or isinstance(item, str) or \
                        len(item) not in (2, 3):
                    raise ConfigError(where, "spec must be (omega_n, zeta[, separation])")
                omega_n = _number(item[0], f"{where}.omega_n", high=nyquist, unit="rad/s")
                if omega_n < FREQUENCY_MIN:
                    raise ConfigError(f"{where}.omega_n", f"must be ≥ {FREQUENCY_MIN:g} rad/s, "
                                      f"got {omega_n:g}")
                zeta = _in_range(item[1], f"{where}.zeta", ZETA_RANGE)
                sep = (_in_range(item[2], f"{where}.separation", SEPARATION_RANGE)
                       if len(item) == 3 else 1.0)
                if sep * omega_n * max(zeta, 1.0) * 2.0 >= nyquist:
                    raise ConfigError(f"{where}.separation", "puts poles above the controller's "
                                      f"Nyquist frequency {nyquist:g} rad/s")
                slowest = -max(p.real for p in spec_poles(omega_n, zeta, n, sep))
                if slowest < FREQUENCY_MIN:
                    raise ConfigError(f"{where}.omega_n", f"the spec gives a pole decaying at "
                                      f"{slowest:g} 1/s: every pole needs −Re p ≥ "
                                      f"{FREQUENCY_MIN:g} 1/s")
            else:
                loop = design.axes[axis]
                M = design.vehicle.axis_inertia(axis)
                omega_n = (min(a.omega for a in loop.absorbers) if loop.absorbers
                           else math.sqrt(loop.beta0 / M))
                zeta, sep = 1.0, 1.0
            out[axis] = (spec_poles(omega_n, zeta, n, sep), (omega_n, zeta, sep))
    return out


def _check_conjugates(poles: list[complex], where: str) -> None:
    pending = sorted(poles, key=lambda p: (p.real, p.imag))
    scale = max(abs(p) for p in poles)
    for p in pending:
        if abs(p.imag) <= 1e-12 * scale:
            continue
        if min(abs(q - p.conjugate()) for q in pending) > 1e-9 * scale:
            raise ConfigError(where, f"{p:g} has no conjugate partner: a real loop needs "
                              "conjugate pairs")
