"""The status word of every controller step: each bit declared once.

A step (the discrete step of :mod:`~vdva_design.model.discrete_controller`, the embedded
step of :mod:`~vdva_design.model.rotors`, the generated C) returns a status word, the sum
of ``1 << bit`` over the bits that hold at that step. :data:`STATUS_WORD` declares every
bit: its number, a short name, what it means, whether it is a fault (the controller could
not do its job at that step, so a run that raises it fails its verdict) and the name of
its C macro (``<PREFIX>_STATUS_<macro>``). Everything else reads it: the guards and the
law set the bits by their constants here, the codegen writes the macros from it,
``metrics.json`` decodes the words by it
(:func:`~vdva_design.pipeline.scenario_run.decode_status`).

Who sets which bits (``part``):

========== ====== ==========================================================================
part       bits   set by
========== ====== ==========================================================================
guard      0–2, 7 the guarded step: a non-finite measurement, setpoint, state or parameter
limit      3–6, 8 the linearising frame: the tilt limits, saturation, the 0.1 m g floor of
                  Eqs. 15–16 (also raised by the continuous law, every mode applies them)
rotors     9, 10  the embedded step's Eq. 1 mixer
rotor      11     a non-finite rotor speed input (absorbers with ``source = "rotor"``, the
                  dynamic notch)
estimator  12, 13 the estimated absorbers' frequency estimators (``source = "estimate"``)
c          15     the generated C alone: a NULL argument (the word is then this bit alone)
========== ====== ==========================================================================

Examples
--------
>>> STATUS_MEANINGS[HELD_STATUS_BIT] == ESTIMATOR_STATUS_BITS[12]
True
>>> [b.macro for b in STATUS_WORD if b.fault]
['MEASUREMENT_NONFINITE', 'SETPOINT_NONFINITE', 'STATE_NONFINITE', 'PARAMS_NONFINITE', \
'ROTOR_PARAMS_INVALID', 'ROTOR_SPEED_NONFINITE', 'NULL_ARGUMENT']
>>> sorted(step_status_bits(rotors=False))
[0, 1, 2, 3, 4, 5, 6, 7, 8]
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "ADAPTIVE_STATUS_BIT",
    "ESTIMATOR_STATUS_BITS",
    "FAULT_BITS",
    "HELD_STATUS_BIT",
    "LIMIT_BITS",
    "MEASUREMENT_STATUS_BIT",
    "NULL_ARGUMENT_STATUS_BIT",
    "PARAMETER_STATUS_BIT",
    "ROTOR_CLIPPED_STATUS_BIT",
    "ROTOR_PARAMETER_STATUS_BIT",
    "SETPOINT_STATUS_BIT",
    "STATE_STATUS_BIT",
    "STATUS_MEANINGS",
    "STATUS_WORD",
    "UNLOCKED_STATUS_BIT",
    "StatusBit",
    "status_bit",
    "step_status_bits",
]


@dataclass(frozen=True)
class StatusBit:
    """One bit of the status word.

    Attributes
    ----------
    bit : int
        Its position: the word holds ``1 << bit`` when it is set.
    name : str
        Short name (a limit's is the name ``metrics.json`` reports it by).
    meaning : str
        What it means, the message ``metrics.json`` decodes it to.
    fault : bool
        True when it means the controller could not do its job at that step (safe output,
        nominal values used): a run that raises it fails its verdict.
    macro : str
        Its C macro, ``<PREFIX>_STATUS_<macro>``.
    part : str
        Which part of a step sets it: ``"guard"``, ``"limit"``, ``"rotors"``, ``"rotor"``
        (the rotor speed input), ``"estimator"`` or ``"c"`` (the generated C's argument
        check; see the module notes).
    """

    bit: int
    name: str
    meaning: str
    fault: bool
    macro: str
    part: str

    @property
    def mask(self) -> int:
        """``1 << bit``: its value in the status word."""
        return 1 << self.bit


#: Every bit of the status word, in bit order.
STATUS_WORD = (
    StatusBit(0, "measurement_nonfinite", "measurement not finite: safe output, state held",
              True, "MEASUREMENT_NONFINITE", "guard"),
    StatusBit(1, "setpoint_nonfinite", "setpoint not finite: safe output, state held",
              True, "SETPOINT_NONFINITE", "guard"),
    StatusBit(2, "state_nonfinite", "controller state not finite: reset to zero",
              True, "STATE_NONFINITE", "guard"),
    StatusBit(3, "attitude_reference_tilt", "attitude reference limited to the tilt limit",
              False, "ATTITUDE_LIMITED", "limit"),
    StatusBit(4, "measured_tilt", "measured tilt beyond the tilt limit (thrust denominator guarded)",
              False, "TILT_GUARDED", "limit"),
    StatusBit(5, "thrust", "thrust saturated", False, "THRUST_SATURATED", "limit"),
    StatusBit(6, "torque", "torque saturated", False, "TORQUE_SATURATED", "limit"),
    StatusBit(7, "parameters_nonfinite",
              "parameters not finite (or m, g, an Ω not > 0): safe output, state held",
              True, "PARAMS_NONFINITE", "guard"),
    StatusBit(8, "vertical_force_floor",
              "vertical force command of Eqs. 15-16 below 0.1 m g: raised to it",
              False, "THRUST_FLOOR", "limit"),
    StatusBit(9, "rotor_clipped", "a rotor force clipped to [0, max_rotor_force]",
              False, "ROTOR_CLIPPED", "rotors"),
    StatusBit(10, "rotor_parameters_invalid",
              "rotor parameters invalid (arm length, drag ratio not in (0, inf), max force not > 0): "
              "design values used", True, "ROTOR_PARAMS_INVALID", "rotors"),
    StatusBit(11, "rotor_speed_nonfinite",
              "rotor speed input not finite: moving absorbers at their nominal Ω",
              True, "ROTOR_SPEED_NONFINITE", "rotor"),
    StatusBit(12, "frequency_held",
              "an estimated absorber holds its frequency (no evidence of a tone: the observed force "
              "below amplitude_min, not yet lasting, or fading)",
              False, "FREQUENCY_HELD", "estimator"),
    StatusBit(13, "frequency_unlocked", "an estimated absorber's frequency estimator is not locked",
              False, "FREQUENCY_UNLOCKED", "estimator"),
    StatusBit(15, "null_argument", "a NULL pointer was passed: nothing done", True, "NULL_ARGUMENT", "c"),
)


def status_bit(name: str) -> StatusBit:
    """The :class:`StatusBit` of short name ``name`` (``KeyError`` if there is none).

    >>> status_bit("thrust").mask
    32
    """
    for b in STATUS_WORD:
        if b.name == name:
            return b
    raise KeyError(name)


#: Bit → meaning, every bit (what ``metrics.json`` decodes a status word by).
STATUS_MEANINGS = {b.bit: b.meaning for b in STATUS_WORD}
#: The fault bits (:attr:`StatusBit.fault`), in bit order.
FAULT_BITS = tuple(b.bit for b in STATUS_WORD if b.fault)
#: The frame's limits by name, each with its bit: what every mode applies and reports.
LIMIT_BITS = {b.name: b.bit for b in STATUS_WORD if b.part == "limit"}

MEASUREMENT_STATUS_BIT = status_bit("measurement_nonfinite").bit
SETPOINT_STATUS_BIT = status_bit("setpoint_nonfinite").bit
STATE_STATUS_BIT = status_bit("state_nonfinite").bit
PARAMETER_STATUS_BIT = status_bit("parameters_nonfinite").bit
ROTOR_CLIPPED_STATUS_BIT = status_bit("rotor_clipped").bit
ROTOR_PARAMETER_STATUS_BIT = status_bit("rotor_parameters_invalid").bit
#: A non-finite rotor speed input (moving absorbers, the dynamic notch).
ADAPTIVE_STATUS_BIT = status_bit("rotor_speed_nonfinite").bit
#: An estimated absorber holds its frequency.
HELD_STATUS_BIT = status_bit("frequency_held").bit
#: An estimated absorber's estimator is not locked.
UNLOCKED_STATUS_BIT = status_bit("frequency_unlocked").bit
#: A NULL argument to the generated C's step (the word is then this bit alone).
NULL_ARGUMENT_STATUS_BIT = status_bit("null_argument").bit
#: The estimators' bits with their meanings.
ESTIMATOR_STATUS_BITS = {b.bit: b.meaning for b in STATUS_WORD if b.part == "estimator"}


def step_status_bits(*, rotors: bool = True, rotor_speed: bool = False,
                     estimators: bool = False) -> dict[int, str]:
    """Bit → meaning of the bits a step can set on valid arguments: the guards' and the
    limits' always, the mixer's with ``rotors``, the rotor speed input's with
    ``rotor_speed``, the estimators' with ``estimators`` (the generated C's part ``"c"``,
    a NULL argument, is declared after them in its header)."""
    parts = {"guard", "limit", *(("rotors",) if rotors else ()),
             *(("rotor",) if rotor_speed else ()), *(("estimator",) if estimators else ())}
    return {b.bit: b.meaning for b in STATUS_WORD if b.part in parts}
