"""The keys of a ``[scenarios.NAME]`` table: timing, references, disturbances, noise, plant.

The parser is :mod:`vdva_design.scenarios.parse` (with :mod:`vdva_design.scenarios.moving`
for a moving frequency and :mod:`vdva_design.scenarios.plant` for the ``plant`` table, whose
keys are :data:`~vdva_design.config_schema.stage_keys.PLANT_KEYS`'). Defaults are a new
scenario's; with ``base`` the preset's. A key in a table with a ``kind`` belongs to the
kinds it lists. Units: s, m, rad, N, N·m.

Examples
--------
>>> by_path = {(k.path, k.kinds): k for k in SCENARIO_KEYS}
>>> by_path[("scenarios.NAME.references.REF_AXIS[].start", ("lissajous",))].default   # 3π s
9.42477796076938
"""

from __future__ import annotations

import math

from vdva_design.config_schema.keys import Key
from vdva_design.design import AXES

__all__ = ["SCENARIO_KEYS", "SPEED_SENSOR_KEYS"]

_S = "scenarios.NAME"
_SEG = f"{_S}.references.REF_AXIS[]"
_DIST = f"{_S}.disturbances[]"
_FREQ = f"{_DIST}.frequency"

#: The rotor speed sensor of the ``[plant]`` table (:class:`~vdva_design.scenarios.plant.SpeedSensor`,
#: :mod:`vdva_design.sim.speed_sensor`): what a design with rotor-driven absorbers is fed.
SPEED_SENSOR_KEYS = (
    Key("plant.speed_sensor_rate", "float", "Hz", math.inf, 0.0, low_open=True, inf_ok=True,
        meaning="Rotor speed telemetry rate (inf: every controller step; rotor-driven absorbers)."),
    Key("plant.speed_sensor_delay", "float", "s", 0.0, 0.0, 1.0, bound="< one telemetry period",
        meaning="Age of each rotor speed sample when it arrives."),
    Key("plant.speed_sensor_noise", "float", "", 0.0, 0.0, 0.5,
        meaning="Standard deviation of each sample's relative error (uniform; 0.01: 1 %)."),
    Key("plant.speed_sensor_dropout", "float", "s", 0.0, 0.0, 10.0,
        bound="< speed_sensor_dropout_interval",
        meaning="Length of each telemetry gap (0: none): samples due in it are lost, the last is held."),
    Key("plant.speed_sensor_dropout_interval", "float", "s", 1.0, 0.0, 1e3, low_open=True,
        meaning="One gap, at a seeded offset, in every slot of this length."),
    Key("plant.speed_sensor_seed", "integer", "", 0, 0,
        meaning="Seed of the sensor's noise and gap offsets (a run is reproducible)."),
    Key("plant.speed_sensor_extrapolate", "boolean", default=False,
        meaning="Feed the last sample extrapolated along the last two to the present (first-order "
                "hold), not held."),
)

_SEGMENTS = (
    Key(f"{_SEG}.kind", "string", choices=("constant", "bezier", "cosine", "lissajous"), required=True,
        meaning="The segment's shape: constant, Bézier step (Eqs. 19–20), cosine (Eq. 21), "
                "Lissajous (Table 2)."),
    Key(f"{_SEG}.start", "float", "s", 0.0, kinds=("constant", "bezier", "cosine"),
        bound="increasing from segment to segment", meaning="When this segment takes over."),
    Key(f"{_SEG}.start", "float", "s", 3.0 * math.pi, kinds=("lissajous",),
        meaning="Switch time (3π s: where x* = y* = 0)."),
    Key(f"{_SEG}.value", "float", "m or rad", 0.0, kinds=("constant",), meaning="The reference."),
    Key(f"{_SEG}.initial", "float", "m or rad", kinds=("bezier",), required=True, example=0.0,
        meaning="Γ_0, the value before t1."),
    Key(f"{_SEG}.final", "float", "m or rad", kinds=("bezier",), required=True, example=1.0,
        meaning="Γ_f, the value after t2."),
    Key(f"{_SEG}.t1", "float", "s", kinds=("bezier",), required=True, example=1.0,
        meaning="Start of the transition."),
    Key(f"{_SEG}.t2", "float", "s", kinds=("bezier",), required=True, example=6.0, bound="> t1",
        meaning="End of the transition."),
    Key(f"{_SEG}.amplitude", "float", "m or rad", kinds=("cosine",), required=True, example=0.2,
        meaning="Amplitude of amplitude·cos(omega·t + phase) + offset, t absolute."),
    Key(f"{_SEG}.omega", "float", "rad/s", kinds=("cosine",), required=True, example=0.5,
        meaning="Its frequency."),
    Key(f"{_SEG}.phase", "float", "rad", 0.0, kinds=("cosine",), meaning="Its phase."),
    Key(f"{_SEG}.offset", "float", "m or rad", 0.0, kinds=("cosine",), meaning="Its offset."),
    Key(f"{_SEG}.amplitude", "float", "m", 10.0, kinds=("lissajous",),
        meaning="A of x* = A cos(kT) cos(T), y* = A cos(kT) sin(T)."),
    Key(f"{_SEG}.k", "float", "", 1.0 / 3.0, kinds=("lissajous",), meaning="The frequency ratio k."),
    Key(f"{_SEG}.time_scale", "float", "1/s", 0.5, kinds=("lissajous",), meaning="T/t."),
    Key(f"{_SEG}.component", "string", default="cos", choices=("cos", "sin"), kinds=("lissajous",),
        meaning="cos: the x* curve; sin: the y* curve."),
)

_FREQUENCY = (
    Key(_FREQ, "table", meaning="How the disturbance's frequency moves (absent: fixed at omega; "
        "the phase stays the exact integral)."),
    Key(f"{_FREQ}.kind", "string", choices=("ramp", "step", "sweep"), required=True,
        meaning="ramp: at a rate, within a range; step: a jump; sweep: a linear chirp."),
    Key(f"{_FREQ}.start", "float", "s", kinds=("ramp", "sweep"), required=True, example=25.0,
        meaning="When the frequency starts to move."),
    Key(f"{_FREQ}.rate", "float", "1/s", kinds=("ramp",), required=True, low=-10.0, high=10.0,
        example=0.2, bound="not 0", meaning="Signed fraction of omega per second."),
    Key(f"{_FREQ}.range", "float", "", kinds=("ramp",), required=True, low=0.0, high=0.9,
        low_open=True, example=0.3, meaning="The frequency stays within omega·(1 ± range)."),
    Key(f"{_FREQ}.bounce", "boolean", default=False, kinds=("ramp",),
        meaning="Reverse at each bound (a triangle) instead of holding there."),
    Key(f"{_FREQ}.stop", "float", "s", kinds=("ramp",), example=45.0,
        bound="> start; required with bounce", meaning="The frequency holds from then on."),
    Key(f"{_FREQ}.stop", "float", "s", kinds=("sweep",), required=True, example=45.0,
        bound="> start", meaning="End of the sweep; the frequency holds from then on."),
    Key(f"{_FREQ}.time", "float", "s", kinds=("step",), required=True, example=25.0,
        meaning="When the frequency jumps."),
    Key(f"{_FREQ}.final", "float", "rad/s", kinds=("step", "sweep"), required=True, low=0.0,
        low_open=True, example=6.0, bound="< π/step", meaning="The frequency after the jump or sweep."),
)

SCENARIO_KEYS: tuple[Key, ...] = (
    Key("scenarios", "table", meaning="The CONFIG's own scenarios, one [scenarios.NAME] table each."),
    Key(_S, "table", meaning="One closed-loop experiment (vdva simulate NAME)."),
    Key(f"{_S}.base", "string", example="paper-1",
        meaning="A preset scenario to start from (its keys are the defaults; the CONFIG's design "
                "flies it)."),
    Key(f"{_S}.description", "string", default="", meaning="One line for the report."),
    Key(f"{_S}.design", "string", choices=("config", "", "paper", "paper-2"), example="config",
        meaning="The design it flies without CONFIG: config or \"\" (the caller's), or a preset."),
    Key(f"{_S}.absorbers", "boolean", default=True,
        meaning="false removes every absorber (the paper's case 2.2)."),
    Key(f"{_S}.duration", "float", "s", 40.0, 0.0, low_open=True, meaning="Length of the run."),
    Key(f"{_S}.step", "float", "s", 1e-3, 0.0, low_open=True, bound="≤ duration",
        meaning="Integration step (RK4)."),
    Key(f"{_S}.references", "table",
        meaning="Planned references of x, y, z, psi (φ*, θ* are computed online, Eqs. 15–16; "
                "an axis not given is held at 0)."),
    Key(f"{_S}.references.REF_AXIS", "table or table[]",
        meaning="The segments of one axis' reference, in time order."),
    *_SEGMENTS,
    Key(f"{_S}.disturbances", "table[]", meaning="Harmonic disturbances of Eq. 3, A·sin(Ω t + phase) "
        "for t > start (absent: the base's, else none)."),
    Key(f"{_DIST}.axis", "string", choices=AXES, required=True,
        meaning="Where it acts: a force on x, y, z, a torque on phi, theta, psi."),
    Key(f"{_DIST}.amplitude", "float", "N or N·m", required=True, example=0.5, meaning="A."),
    Key(f"{_DIST}.omega", "float", "rad/s", low=0.0, required=True, example=7.0,
        bound="> 0 with a frequency table", meaning="Ω."),
    Key(f"{_DIST}.start", "float", "s", 0.0, meaning="The disturbance is zero until then."),
    Key(f"{_DIST}.phase", "float", "rad", 0.0, meaning="Phase, t absolute (sin(Ω t + phase))."),
    *_FREQUENCY,
    Key(f"{_S}.noise", "table or false", meaning="Sensor noise of Eq. 23 (false: none; absent: the base's)."),
    Key(f"{_S}.noise.amplitude", "float", "rad", 0.25, 0.0, meaning="Γ of Eq. 23 (m on a position axis)."),
    Key(f"{_S}.noise.axes", "string[]", default=["phi", "theta", "psi"], choices=AXES,
        meaning="The measured components that get noise."),
    Key(f"{_S}.noise.seed", "integer", "", 23, 0, meaning="Seed of the noise (a run is reproducible)."),
    Key(f"{_S}.initial_pose", "float[6]", "m, rad", example=[0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        bound="|phi|, |theta| < π/2",
        meaning="x, y, z, φ, θ, ψ at t = 0 (absent: the references at t = 0, level)."),
    Key(f"{_S}.initial_rates", "float[6]", "m/s, rad/s", [0.0] * 6, meaning="The rates at t = 0."),
    Key(f"{_S}.metrics_window", "float[2]", "s", example=[25.0, 30.0],
        bound="0 ≤ t0 < t1 ≤ duration", meaning="[t0, t1] of the metrics (absent: the last 5 s)."),
    Key(f"{_S}.plant", "table", meaning="A [plant] table (same keys), read key by key over the "
        "CONFIG's."),
    *SPEED_SENSOR_KEYS,
    Key(f"{_S}.expected_failures", "table[]",
        meaning="Failures this scenario exists to show: listed apart, never hidden, never a pass."),
    Key(f"{_S}.expected_failures[].match", "string", required=True, low=1, example="rotor force",
        meaning="A failure is expected when its message contains this text."),
    Key(f"{_S}.expected_failures[].reason", "string", required=True, low=1,
        example="the disturbance is beyond the rotors' authority",
        meaning="Why, and what the run still shows."),
)
