"""The layouts of the step's vectors: each entry of ``p`` and of ``xi`` declared once.

A :class:`Layout` is an ordered tuple of :class:`Field` s: an entry's name (also its member
in the generated C's ``<prefix>_params`` or ``<prefix>_state``), its unit, its symbol, what
it is, and how its value is read from the layout's source (a :class:`~vdva_design.design.Design`
for the step's vectors). The names, the values, the C members and their comments, the
indices a step reads its entries by and the parameters the guard requires > 0 all come
from the one declaration, so no list of names stands beside a list of values.

The layouts (every one a function of the design's structure: its absorbers, the command
filter, whether an absorber moves):

* :func:`step_layout`, the parameters ``p`` of the discrete step
  (:mod:`~vdva_design.model.discrete_controller`): :data:`VEHICLE`, per axis β0, β1 and per
  absorber k_a, Ω, cos ΩT, sin ΩT (a moving one: then its range, an estimated one its
  estimator's entries), :func:`filter_fields`, :data:`LIMITS`, with moving absorbers the
  period T; :func:`embedded_layout` adds :data:`ROTORS` (Eq. 1's mixer,
  :mod:`~vdva_design.model.rotors`). A baseline's step (:mod:`~vdva_design.model.baseline_law`)
  shares the vehicle, filter and limit fields.
* :func:`state_layout`, the controller state ``xi``: per absorber η and η̇ (a moving one:
  χ = η̇/Ω_k) and an estimated one's estimator and observer, then the command filter's
  φ_c, φ̇_c, θ_c, θ̇_c; zero at rest.

Examples
--------
>>> from vdva_design.design import paper_design
>>> d = paper_design()
>>> p = step_layout(d)
>>> p.names[:9]
('m', 'g', 'Jx', 'Jy', 'Jz', 'Jr', 'Omega_n', 'beta0_x', 'beta1_x')
>>> p.numbers(d)["ka_x_0"], p.describe("ka_x_0")          # m_a Ω² = 0.49·25
(12.25, 'axis x absorber 1 stiffness k_a = m_a Omega^2, N/m')
>>> s = state_layout(d)
>>> s.names[:2], s.block(list(range(len(s))), ("x", 0))
(('eta_x_0', 'deta_x_0'), {'eta': 0, 'rate': 1})
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property, lru_cache
from typing import Any

import numpy as np
from scipy.linalg import expm

from vdva_design.design import AXES, POSITION_AXES, Design
from vdva_design.model.adaptive_absorbers import absorber_parameter_names
from vdva_design.model.equations import command_filter
from vdva_design.model.estimating_absorbers import (
    POSITIVE_PARAMETERS,
    describe_estimator_name,
    estimator_numbers,
    estimator_parameter_names,
    estimator_state_names,
)
from vdva_design.model.numbers import axis_numbers

__all__ = ["LIMITS", "ROTORS", "VEHICLE", "Field", "Layout", "embedded_layout", "filter_fields",
           "filter_zoh", "state_layout", "step_layout"]


@dataclass(frozen=True)
class Field:
    """One entry of a vector.

    Attributes
    ----------
    name : str
        Its name; the member of the same name in the generated C's struct.
    unit : str
        Its unit ("-": dimensionless).
    symbol : str
        Its symbol in the paper or the module notes.
    meaning : str
        What it is (the C comment is ``"<meaning>, <unit>"``).
    value : callable or None
        Its value read from the layout's source (a design for the step's vectors); None
        for a state entry, zero at rest.
    positive : bool
        The step divides by it: the guard requires it > 0.
    group : tuple
        The block it belongs to (an absorber's ``(axis, k)``, or ``()``).
    role : str
        Its name within the group (the key of :meth:`Layout.block`).
    """

    name: str
    unit: str
    symbol: str
    meaning: str
    value: Callable[[Any], float] | None = None
    positive: bool = False
    group: tuple = ()
    role: str = ""

    @property
    def description(self) -> str:
        """``"<meaning>, <unit>"``: the comment of its C member."""
        return f"{self.meaning}, {self.unit}"


@dataclass(frozen=True)
class Layout:
    """An ordered vector of :class:`Field` s (see the module notes)."""

    fields: tuple[Field, ...]

    def __len__(self) -> int:
        return len(self.fields)

    def __add__(self, other: Layout) -> Layout:
        return Layout(self.fields + other.fields)

    @cached_property
    def names(self) -> tuple[str, ...]:
        """The entries' names, in order."""
        return tuple(f.name for f in self.fields)

    @cached_property
    def _index(self) -> dict[str, int]:
        return {n: i for i, n in enumerate(self.names)}

    def index(self, name: str) -> int:
        """The position of entry ``name`` (``KeyError`` if there is none)."""
        return self._index[name]

    def field(self, name: str) -> Field:
        """The :class:`Field` of entry ``name``."""
        return self.fields[self._index[name]]

    def describe(self, name: str) -> str:
        """The meaning and unit of entry ``name`` (:attr:`Field.description`)."""
        return self.field(name).description

    def numbers(self, source) -> dict[str, float]:
        """Name → value of every entry, read from ``source`` (floats)."""
        return {f.name: float(f.value(source)) for f in self.fields}

    def values(self, source) -> np.ndarray:
        """The vector of ``source``: each entry's value, in order (float array)."""
        return np.array([f.value(source) for f in self.fields], dtype=float)

    def zeros(self) -> np.ndarray:
        """The vector at rest: zeros."""
        return np.zeros(len(self.fields))

    def entries(self, vector) -> dict[str, Any]:
        """Name → the entry of ``vector`` (an array, a CasADi vector) at its position."""
        return {n: vector[i] for i, n in enumerate(self.names)}

    def block(self, vector, group: tuple) -> dict[str, Any]:
        """Role → the entry of ``vector`` of every field of ``group``, in order."""
        return {f.role: vector[i] for i, f in enumerate(self.fields) if f.group == group}

    def positive_names(self) -> tuple[str, ...]:
        """The entries the step divides by (:attr:`Field.positive`), in order."""
        return tuple(f.name for f in self.fields if f.positive)


def _attr(path: str):
    """The value of the attribute ``path`` (dotted) of a design, as a :attr:`Field.value`."""
    def read(design):
        obj = design
        for part in path.split("."):
            obj = getattr(obj, part)
        return obj
    return read


def _item(path: str, i: int):
    def read(design):
        return _attr(path)(design)[i]
    return read


#: The vehicle: Eq. 3's parameters, read from ``design.vehicle``.
VEHICLE = Layout((
    Field("m", "kg", "m", "vehicle mass", _attr("vehicle.mass"), positive=True),
    Field("g", "m/s^2", "g", "gravitational acceleration", _attr("vehicle.g"), positive=True),
    Field("Jx", "kg m^2", "J_x", "inertia about x", _item("vehicle.inertia", 0)),
    Field("Jy", "kg m^2", "J_y", "inertia about y", _item("vehicle.inertia", 1)),
    Field("Jz", "kg m^2", "J_z", "inertia about z", _item("vehicle.inertia", 2)),
    Field("Jr", "kg m^2", "J_r", "rotor inertia of the gyroscopic term of Eq. 3",
          _attr("vehicle.rotor_inertia")),
    Field("Omega_n", "rad/s", "Ω_n", "residual rotor speed of Eq. 3", _attr("vehicle.rotor_speed")),
))

#: The limits of the linearising frame, read from ``design.controller``.
LIMITS = Layout((
    Field("tilt_limit", "rad", "tilt limit",
          "largest |phi|, |theta| commanded and assumed by the thrust guard",
          _attr("controller.tilt_limit")),
    Field("max_thrust", "N", "u_max", "thrust saturation (u in [0, max])", _attr("controller.max_thrust")),
    *(Field(f"max_torque_{a}", "N m", f"τ_{a},max", f"|tau_{a}| saturation",
            _item("controller.max_torque", i)) for i, a in enumerate(("phi", "theta", "psi"))),
))

#: Eq. 1's mixer, read from ``design.vehicle``: what the embedded step appends.
ROTORS = Layout((
    Field("arm_length", "m", "l", "arm length l of Eq. 1", _attr("vehicle.arm_length")),
    Field("drag_coefficient", "m", "d", "rotor drag-to-thrust ratio d of Eq. 1",
          _attr("vehicle.drag_coefficient")),
    Field("max_rotor_force", "N (INFINITY: none)", "F_max", "per-rotor thrust limit",
          _attr("vehicle.max_rotor_force")),
))

_PERIOD = Field("period", "s", "T", "controller period T = 1/rate of the moving absorbers' cos, "
                "sin of Omega_k T", lambda d: 1.0 / d.controller.rate, positive=True)


def filter_zoh(omega: float, zeta: float, period: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact ZOH map (A_d, B_d) of the command filter ẍ = ω²(u − x) − 2ζω ẋ over ``period`` s.

    A and B are read off the model's filter (:func:`vdva_design.model.equations.command_filter`,
    linear in its input and state).
    """
    w2, damping = omega**2, 2.0 * zeta * omega
    A = np.array([[0.0, 1.0], [command_filter(0.0, 1.0, 0.0, w2, damping),
                               command_filter(0.0, 0.0, 1.0, w2, damping)]])
    B = np.array([[0.0], [command_filter(1.0, 0.0, 0.0, w2, damping)]])
    M = np.zeros((3, 3))
    M[:2, :2] = A * period
    M[:2, 2:] = B * period
    E = expm(M)
    return E[:2, :2], E[:2, 2]


@lru_cache(maxsize=64)
def _filter_map(omega: float, zeta: float, period: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """:func:`filter_zoh` as tuples, memoised: the six filter fields read one map."""
    Ad, Bd = filter_zoh(omega, zeta, period)
    return tuple(map(tuple, Ad)), tuple(Bd)


def _zoh(design: Design, i: int, j: int | None = None) -> float:
    c = design.controller
    Ad, Bd = _filter_map(c.filter_omega, c.filter_zeta, 1.0 / c.rate)
    return Bd[i] if j is None else Ad[i][j]


def filter_fields(design: Design) -> Layout:
    """The command filter's ZOH map and coefficients (with ``attitude_reference = "filter"``;
    empty without it)."""
    if design.controller.attitude_reference != "filter":
        return Layout(())
    units = {(0, 0): "-", (0, 1): "s", (1, 0): "1/s", (1, 1): "-"}
    zoh = [Field(f"filter_a{i + 1}{j + 1}", units[i, j], f"A_d[{i}][{j}]",
                 f"command filter {'ZOH map ' if (i, j) == (0, 0) else ''}A_d[{i}][{j}]",
                 lambda d, i=i, j=j: _zoh(d, i, j)) for i in range(2) for j in range(2)]
    zoh += [Field(f"filter_b{i + 1}", ("-", "1/s")[i], f"B_d[{i}]", f"command filter B_d[{i}]",
                  lambda d, i=i: _zoh(d, i)) for i in range(2)]
    return Layout((*zoh,
                   Field("filter_w2", "1/s^2", "ω_f²", "command filter omega^2",
                         lambda d: d.controller.filter_omega**2),
                   Field("filter_2zw", "1/s", "2ζ_fω_f", "command filter 2 zeta omega",
                         lambda d: 2.0 * d.controller.filter_zeta * d.controller.filter_omega)))


def _absorber(design: Design, a: str, k: int):
    return design.axes[a].absorbers[k]


def _period(design: Design) -> float:
    return 1.0 / design.controller.rate


@lru_cache(maxsize=64)
def _estimator_numbers(ab, period: float) -> tuple[float, ...]:
    """:func:`estimator_numbers`, memoised: an estimator's fields read one call."""
    return tuple(estimator_numbers(ab, period))


def _foreign(name: str, text: str, value, group: tuple, positive: bool = False) -> Field:
    """A :class:`Field` of an entry named and described by another module (the estimators')."""
    meaning, unit = text.rsplit(", ", 1)
    role = name[:-len(f"_{group[0]}_{group[1]}")]
    return Field(name, unit, role, meaning, value, positive=positive, group=group, role=role)


def _moving_fields(design: Design, a: str, k: int) -> list[Field]:
    """The entries of moving absorber ``k`` of ``a`` after its four: its range (and harmonic)
    or its estimator's."""
    ab, g, n = design.axes[a].absorbers[k], (a, k), k + 1
    if ab.estimated:
        names = estimator_parameter_names(a, k)
        return [_range_field(nm, g) if nm.startswith("omega_m") else _foreign(
            nm, describe_estimator_name(nm),
            lambda d, i=i: _estimator_numbers(_absorber(d, a, k), _period(d))[i], g,
            positive=nm.split("_")[0] in POSITIVE_PARAMETERS) for i, nm in enumerate(names)]
    if not ab.adaptive:
        return []
    harmonic, low, high = absorber_parameter_names(a, k)
    return [Field(harmonic, "-", "k", f"axis {a} absorber {n} harmonic k: Omega_k = k * rotor_speed",
                  lambda d: _absorber(d, a, k).harmonic, group=g, role="harmonic"),
            _range_field(low, g), _range_field(high, g)]


def _range_field(name: str, group: tuple) -> Field:
    a, k = group
    bound = name.split("_")[1]
    return Field(name, "rad/s", f"Ω_{bound}", f"axis {a} absorber {k + 1} "
                 f"{'lowest' if bound == 'min' else 'highest'} frequency Omega_k (the clamp of its "
                 "moving frequency)", lambda d: getattr(_absorber(d, a, k), f"omega_{bound}"),
                 positive=True, group=group, role=f"omega_{bound}")


def _axis_fields(design: Design, a: str) -> list[Field]:
    """β0, β1 of axis ``a``, then per absorber k_a, Ω, cos ΩT, sin ΩT and its moving entries."""
    pos = a in POSITION_AXES
    stiff = "N/m" if pos else "N m/rad"
    out = [Field(f"beta0_{a}", stiff, "β0", f"axis {a} proportional gain beta0 (Eq. 14)",
                 lambda d: axis_numbers(d, a)[1]),
           Field(f"beta1_{a}", "N s/m" if pos else "N m s/rad", "β1", f"axis {a} derivative gain beta1",
                 lambda d: axis_numbers(d, a)[2])]
    for k in range(len(design.axes[a].absorbers)):
        g, n = (a, k), k + 1
        out += [
            Field(f"ka_{a}_{k}", stiff, "k_a", f"axis {a} absorber {n} stiffness k_a = m_a Omega^2",
                  lambda d, k=k: axis_numbers(d, a)[3 + k], group=g, role="ka"),
            Field(f"omega_{a}_{k}", "rad/s", "Ω", f"axis {a} absorber {n} frequency Omega",
                  lambda d, k=k: _absorber(d, a, k).omega, positive=True, group=g, role="omega"),
            Field(f"cos_{a}_{k}", "-", "cos ΩT", f"axis {a} absorber {n} cos(Omega T) of its ZOH map",
                  lambda d, k=k: math.cos(_absorber(d, a, k).omega * _period(d)), group=g, role="cos"),
            Field(f"sin_{a}_{k}", "-", "sin ΩT", f"axis {a} absorber {n} sin(Omega T) of its ZOH map",
                  lambda d, k=k: math.sin(_absorber(d, a, k).omega * _period(d)), group=g, role="sin"),
            *_moving_fields(design, a, k)]
    return out


def step_layout(design: Design) -> Layout:
    """The parameters ``p`` of the discrete step of ``design`` (see the module notes)."""
    axes = Layout(tuple(f for a in AXES for f in _axis_fields(design, a)))
    period = Layout((_PERIOD,)) if design.adaptive_absorbers() else Layout(())
    return VEHICLE + axes + filter_fields(design) + LIMITS + period


def embedded_layout(design: Design, *, rotors: bool = True) -> Layout:
    """The parameters of the embedded step: :func:`step_layout`, then :data:`ROTORS` (with ``rotors``)."""
    return step_layout(design) + (ROTORS if rotors else Layout(()))


def _state_fields(design: Design, a: str, k: int) -> list[Field]:
    ab, g, n = design.axes[a].absorbers[k], (a, k), k + 1
    unit = "m" if a in POSITION_AXES else "rad"
    rate = (Field(f"chi_{a}_{k}", unit, "χ", f"axis {a} absorber {n} rate over frequency "
                  "(deta/dt)/Omega_k", group=g, role="rate") if ab.adaptive else
            Field(f"deta_{a}_{k}", f"{unit}/s", "η̇", f"axis {a} absorber {n} rate deta/dt",
                  group=g, role="rate"))
    out = [Field(f"eta_{a}_{k}", unit, "η", f"axis {a} absorber {n} displacement eta", group=g,
                 role="eta"), rate]
    if ab.estimated:
        out += [_foreign(nm, describe_estimator_name(nm), None, g) for nm in estimator_state_names(a, k)]
    return out


def state_layout(design: Design) -> Layout:
    """The controller state ``xi`` of ``design`` (see the module notes); zero at rest."""
    absorbers = tuple(f for a in AXES for k in range(len(design.axes[a].absorbers))
                      for f in _state_fields(design, a, k))
    if design.controller.attitude_reference != "filter":
        return Layout(absorbers)
    filt = tuple(f for a in ("phi", "theta") for f in (
        Field(f"{a}_c", "rad", f"{a}_c", f"command filter output {a}_c", group=("filter",), role=a),
        Field(f"d{a}_c", "rad/s", f"d{a}_c", f"command filter rate {a}_c'", group=("filter",),
              role=f"d{a}")))
    return Layout(absorbers + filt)
