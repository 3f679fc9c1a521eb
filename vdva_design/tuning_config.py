"""The options of :func:`vdva_design.tuning.tune` and the ``[tuning]`` table of a config.

Everything a user can get wrong is checked here, before any algorithm runs, and
raised as a :class:`~vdva_design.config.ConfigError` that names the field: unknown
methods and keys, non-positive bounds, right-half-plane or super-Nyquist poles,
pole sets that are not conjugate-closed or not 2N + 2 long.

Examples
--------
>>> from vdva_design.config import paper_design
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

from .config import AXES, ConfigError, Design, reject_unknown_keys

__all__ = ["BOUND_KEYS", "METHODS", "AxisBounds", "default_bounds", "spec_poles",
           "tuning_options", "validate_options", "validate_requests"]

#: Tuning methods by name.
METHODS = ("paper", "place", "optimal")

#: Bounds of the ``optimal`` method.
BOUND_KEYS = ("beta0_min", "beta1_max", "effort_max", "damping_min")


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
            integer: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or (
            integer and not isinstance(value, int)):
        kind = "an integer" if integer else "a number"
        raise ConfigError(where, f"must be {kind}, got {value!r}")
    value = float(value)
    if not math.isfinite(value) or value <= low:
        raise ConfigError(where, f"must be finite and > {low:g}, got {value!r}")
    if high is not None and value >= high:
        raise ConfigError(where, f"must be < {high:g}, got {value:g}")
    return value


def _pole_list(raw, where: str) -> list[complex]:
    if not isinstance(raw, Sequence) or isinstance(raw, str):
        raise ConfigError(where, "must be a list of poles ([re, im] pairs or numbers)")
    out = []
    for k, p in enumerate(raw):
        if isinstance(p, Sequence) and not isinstance(p, str) and len(p) == 2:
            re_, im_ = (_real(x, f"{where}[{k}]") for x in p)
            out.append(complex(re_, im_))
        elif isinstance(p, complex):
            out.append(p)
        else:
            out.append(complex(_real(p, f"{where}[{k}]"), 0.0))
    return out


def _real(x, where: str) -> float:
    if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
        raise ConfigError(where, f"must be a finite number or [re, im] pair, got {x!r}")
    return float(x)


def validate_options(design, method, bounds, damping_weight, starts, seed):
    if method not in METHODS:
        raise ConfigError("method", f"unknown method {method!r}; allowed: {', '.join(METHODS)}")
    if isinstance(damping_weight, bool) or not isinstance(damping_weight, int | float) or not (
            0.0 <= damping_weight < 1.0):
        raise ConfigError("tuning.damping_weight", f"must be in [0, 1), got {damping_weight!r}")
    weight = float(damping_weight)
    starts = int(_number(starts, "tuning.starts", integer=True))
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError("tuning.seed", f"must be a non-negative integer, got {seed!r}")
    if bounds is not None and not isinstance(bounds, Mapping):
        raise ConfigError("tuning.bounds", "must be a table of bounds and/or axes")
    bounds = dict(bounds or {})
    common = {}
    per_axis: dict[str, dict] = {a: {} for a in AXES}
    for key, value in bounds.items():
        if key in AXES:
            if not isinstance(value, Mapping):
                raise ConfigError(f"tuning.bounds.{key}", "must be a table of bounds")
            for k2, v2 in value.items():
                if k2 not in BOUND_KEYS:
                    raise ConfigError(f"tuning.bounds.{key}.{k2}",
                                      f"unknown bound; allowed: {', '.join(BOUND_KEYS)}")
                per_axis[key][k2] = _bound(k2, v2, f"tuning.bounds.{key}.{k2}")
        elif key in BOUND_KEYS:
            common[key] = _bound(key, value, f"tuning.bounds.{key}")
        else:
            raise ConfigError(f"tuning.bounds.{key}",
                              f"unknown bound or axis; allowed: {', '.join(BOUND_KEYS + AXES)}")
    resolved = {a: replace(default_bounds(design, a), **{**common, **per_axis[a]}) for a in AXES}
    return resolved, weight, starts, seed


def _bound(key: str, value, where: str) -> float:
    high = 1.0 + 1e-12 if key == "damping_min" else None
    return _number(value, where, high=high)


def validate_requests(design: Design, poles: Mapping, spec: Mapping) -> dict[str, tuple]:
    nyquist = math.pi * design.controller.rate
    for axis in list(poles) + list(spec):
        if axis not in AXES:
            raise ConfigError(f"tuning.place.{axis}", f"unknown axis; allowed: {', '.join(AXES)}")
    out = {}
    for axis in AXES:
        n = len(design.axes[axis].absorbers)
        where = f"tuning.place.{axis}"
        if axis in poles:
            req = [complex(p) for p in _pole_list(list(poles[axis]), f"{where}.poles")]
            if len(req) != 2 * n + 2:
                raise ConfigError(f"{where}.poles", f"needs {2 * n + 2} poles for {n} absorber(s) "
                                  f"on axis {axis}, got {len(req)}")
            for k, p in enumerate(req):
                if not p.real < 0:
                    raise ConfigError(f"{where}.poles[{k}]", f"{p:g} is not in the open left "
                                      "half-plane: only stable poles can be placed")
                if abs(p) >= nyquist:
                    raise ConfigError(f"{where}.poles[{k}]", f"|{p:g}| = {abs(p):g} rad/s is at "
                                      f"or above the controller's Nyquist frequency {nyquist:g} rad/s")
            _check_conjugates(req, f"{where}.poles")
            out[axis] = (tuple(req), None)
        else:
            if axis in spec:
                item = tuple(spec[axis])
                if len(item) not in (2, 3):
                    raise ConfigError(where, "spec must be (omega_n, zeta[, separation])")
                omega_n = _number(item[0], f"{where}.omega_n", high=nyquist)
                zeta = _number(item[1], f"{where}.zeta")
                sep = _number(item[2], f"{where}.separation") if len(item) == 3 else 1.0
                if sep * omega_n * max(zeta, 1.0) * 2.0 >= nyquist:
                    raise ConfigError(f"{where}.separation", "puts poles above the controller's "
                                      f"Nyquist frequency {nyquist:g} rad/s")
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
