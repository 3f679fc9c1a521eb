"""The keys of the later stages' tables: ``[tuning]``, ``[plant]``, ``[build]``, ``[robust]``.

Their parsers are :mod:`vdva_design.tuning.options`, :mod:`vdva_design.scenarios.plant`,
:mod:`vdva_design.pipeline.build_options` and :mod:`vdva_design.pipeline.robust_spec`; those
stages come after this one, so their defaults and ranges are stated here and
``tests/test_config_schema.py`` checks that every parser agrees.

Examples
--------
>>> by_path = {k.path: k for k in STAGE_KEYS}
>>> by_path["plant.delay_samples"].range_text()
'[0, 100]'
>>> [k.name for k in STAGE_KEYS if k.path.startswith("tuning.bounds.AXIS.")]
['beta0_min', 'beta1_max', 'effort_max', 'damping_min']
"""

from __future__ import annotations

import math
from dataclasses import replace

from vdva_design.config_schema.keys import FREQUENCY_MIN, Key

__all__ = ["PLANT_KEYS", "ROBUST_PARAMETERS", "STAGE_KEYS"]

_SEED_MAX = 2**63 - 1
_NYQUIST = "< min(π·rate, 1e5) rad/s"
_RELATIVE = 0.9            # |relative error| ≤ this: an error of −100 % would leave no vehicle

_BOUNDS = (
    Key("tuning.bounds.beta0_min", "float", "N/m", None, 0.0, low_open=True, angle_unit="N·m/rad",
        example=1.0, bound="√(β0_min/M) in 1e-3..ω_max",
        meaning="optimal: floor on β0 (a constant force F leaves an error F/β0)."),
    Key("tuning.bounds.beta1_max", "float", "N·s/m", None, 0.0, low_open=True,
        angle_unit="N·m·s/rad", example=50.0, bound="β1_max/M in 1e-3..ω_max",
        meaning="optimal: ceiling on β1 (absent: M·2π·rate/10)."),
    Key("tuning.bounds.effort_max", "float", "N or N·m", None, 1e-9, 1e9, example=10.0,
        meaning="optimal: ceiling on the peak |v| in the paper's disturbed hover."),
    Key("tuning.bounds.damping_min", "float", "", None, 0.0, 1.0, low_open=True, example=0.1,
        meaning="optimal: floor on the smallest damping ratio of the closed-loop poles."),
)

_TUNING = (
    Key("tuning.damping_weight", "float", "", 0.0, 0.0, 1.0, high_open=True,
        meaning="optimal: w of the objective (1 − w)·α/α_ref + w·ζ_min."),
    Key("tuning.starts", "integer", "", 16, 1, 256,
        meaning="optimal: seeded multi-start points of the global search."),
    Key("tuning.seed", "integer", "", 0, 0, _SEED_MAX, meaning="optimal: the search's seed."),
    Key("tuning.bounds", "table",
        meaning="optimal: bounds for every axis, or a [tuning.bounds.AXIS] table for one."),
    *_BOUNDS,
    Key("tuning.bounds.AXIS", "table", meaning="optimal: the bounds of one axis, over the common ones."),
    *(replace(k, path=k.path.replace("bounds.", "bounds.AXIS."), meaning=k.meaning.replace(
        "optimal: ", "optimal, this axis: ")) for k in _BOUNDS),
    Key("tuning.place", "table", meaning="place: one [tuning.place.AXIS] table per axis it places."),
    Key("tuning.place.AXIS", "table", meaning="place: poles, or a spec (omega_n, zeta[, separation]) "
        "(absent: the quadruple pole at −Ω_1)."),
    Key("tuning.place.AXIS.poles", "pole[]", "1/s", None, max_items=10,
        example=[[-4, 0], [-5, 0], [-6, 1], [-6, -1]],
        bound="2N + 2 of them, conjugate-closed, −Re p ≥ 1e-3, |p| < min(π·rate, 1e5)",
        meaning="The closed-loop poles, as [re, im] pairs or numbers."),
    Key("tuning.place.AXIS.omega_n", "float", "rad/s", None, FREQUENCY_MIN, 1e5, high_open=True,
        example=20.0, bound=_NYQUIST, meaning="The spec's dominant pair: natural frequency (with zeta)."),
    Key("tuning.place.AXIS.zeta", "float", "", None, 1e-2, 100.0, example=1.0,
        bound="required with omega_n", meaning="The spec's dominant pair: damping ratio."),
    Key("tuning.place.AXIS.separation", "float", "", 1.0, 1e-3, 1e3,
        bound="every pole below π·rate",
        meaning="The N other pairs sit at separation × omega_n."),
)

#: The keys of a ``[plant]`` table (also a scenario's ``plant`` table, by the same names).
PLANT_KEYS = (
    Key("plant", "table", meaning="The plant every scenario of this CONFIG flies (the "
        "controller always sees its design)."),
    Key("plant.model", "string", default="ideal", choices=("ideal", "rigid-body"),
        meaning="Eq. 3 with the design's parameters, or the independent 6-DoF rigid body."),
    Key("plant.mass_error", "float", "", 0.0, -_RELATIVE, _RELATIVE,
        meaning="Relative error of the true mass (0.1: 10 % heavier; rigid body)."),
    Key("plant.inertia_error", "float[3]", "", [0.0] * 3, -_RELATIVE, _RELATIVE,
        meaning="Relative errors of the true Jx, Jy, Jz (rigid body)."),
    Key("plant.arm_length_error", "float", "", 0.0, -_RELATIVE, _RELATIVE,
        meaning="Relative error of the true arm length (rigid body)."),
    Key("plant.com_offset", "float[3]", "m", [0.0] * 3, -10.0, 10.0,
        meaning="Centre of mass from the geometric centre, body frame (rigid body)."),
    Key("plant.motor_time_constant", "float", "s", None, 0.0, 1.0, example=0.02,
        meaning="True motor lag τ_m (absent: vehicle.motor_time_constant; rigid body)."),
    Key("plant.rotor_speed_max", "float", "rad/s", math.inf, 1.0, inf_ok=True,
        meaning="Rotor speed limit (inf: none; rigid body)."),
    Key("plant.linear_drag", "float[3]", "N/(m/s)", [0.0] * 3, 0.0, 1e3,
        meaning="Parasitic drag on the world velocity (rigid body)."),
    Key("plant.geometry", "string", default="plus", choices=("plus", "x"),
        meaning="Rotor layout (Eq. 1 is plus; rigid body)."),
    Key("plant.delay_samples", "integer", "periods", 0, 0, 100,
        meaning="Measurement delay, whole controller periods."),
    Key("plant.bias", "float[6]", "m, rad", [0.0] * 6, -10.0, 10.0,
        meaning="Constant measurement bias on x, y, z, φ, θ, ψ."),
)

_BUILD = (
    Key("build", "table", meaning="What vdva build flies and compares."),
    Key("build.scenarios", "string[]", example=["paper-1-disturbed"],
        meaning="Scenario names the build flies (absent: the CONFIG's own, else paper-1-disturbed; "
                "without CONFIG the paper's)."),
    Key("build.comparisons", "string[]", default=["feed-forward", "sampled"],
        choices=("feed-forward", "sampled"), bound="each at most once",
        meaning="The report's comparisons: command filter against none, continuous against sampled."),
    Key("build.compare_on", "string", example="paper-1-disturbed", bound="among build.scenarios",
        meaning="The scenario the comparisons run on (absent: paper-1-disturbed when flown)."),
    Key("build.robust_runs", "integer", "", 32, 0, 10_000,
        meaning="Runs of the report's Monte Carlo study (0: none)."),
    Key("build.ulog_rate", "float", "Hz", 0.0, 0.0, 1e5,
        meaning="Also write each scenario's run as simulations/<scenario>/run.ulg, a PX4 ULog at this "
                "rate (as vdva simulate --ulog; the run's own rate when higher than it; 0: none)."),
    Key("build.plant_compare_on", "string", example="paper-1", bound='among build.scenarios; "": none',
        meaning="The scenario flown on Eq. 3 and the rigid body (absent: paper-1 when flown, else "
                "compare_on)."),
)

#: The uncertain parameters of ``[robust]``: name → (type, unit, low, high, meaning), in the
#: stream order of the seeding.
ROBUST_PARAMETERS = {
    "mass_error": ("float", "", -_RELATIVE, _RELATIVE, "relative error of the true mass (rigid body)"),
    "inertia_error": ("float", "", -_RELATIVE, _RELATIVE,
                      "relative errors of Jx, Jy, Jz, three independent draws (rigid body)"),
    "arm_length_error": ("float", "", -_RELATIVE, _RELATIVE, "relative error of the arm length (rigid body)"),
    "motor_time_constant": ("float", "s", 0.0, 1.0, "the motor lag τ_m (rigid body)"),
    "delay_samples": ("integer", "periods", 0, 100, "measurement delay, whole controller periods"),
    "disturbance_omega_error": ("float", "", -0.9, 0.9,
                                "Ω → Ω(1 + ε), one draw per distinct nominal frequency"),
    "disturbance_amplitude_error": ("float", "", -1.0, 10.0, "A → A(1 + ε), one draw per disturbance"),
}

_ROBUST = (
    Key("robust", "table", meaning="The Monte Carlo study of vdva robust (and of the build's report)."),
    Key("robust.runs", "integer", "", 100, 1, 1_000_000, meaning="Number of runs."),
    Key("robust.seed", "integer", "", 0, 0, _SEED_MAX,
        meaning="Run k's parameter j is drawn from SeedSequence(seed, spawn_key=(k, j))."),
    Key("robust.scenario", "string", default="paper-1-disturbed", low=1,
        meaning="The scenario every run flies."),
    Key("robust.mode", "string", choices=("continuous", "sampled", "c"), example="sampled",
        meaning="The controller flown (absent: sampled with the rigid body or a delay, else continuous)."),
    Key("robust.plant", "string", choices=("ideal", "rigid-body"), example="rigid-body",
        meaning="The plant every run flies (absent: [plant] model, else ideal)."),
    Key("robust.duration", "float", "s", None, 1e-6, 1e6, example=20.0,
        meaning="Overrides the scenario's duration."),
    Key("robust.attenuation", "string", default="linear", choices=("linear", "simulated"),
        meaning="What a run's attenuation is measured against."),
    Key("robust.bound_position", "float", "m", 1.0, 1e-9, 1e6,
        meaning="A run whose |e| on x, y, z exceeds it is unbounded on that axis."),
    Key("robust.bound_angle", "float", "rad", 0.5, 1e-9, 1e6,
        meaning="The same on φ, θ, ψ."),
    Key("robust.attenuation_target", "float", "dB", 20.0, 0.0, 400.0,
        meaning="The 5th-percentile attenuation each disturbed axis should keep; robust.md says "
                "per axis whether it does and, where not, which drawn parameter drives it."),
    Key("robust.omega_error", "string", choices=("per-frequency", "common"), example="common",
        meaning="One Ω error per distinct nominal frequency, or one shared by all (one rotor "
                "speed; absent: common for a design with rotor-driven absorbers, else per-frequency)."),
    *(Key(f"robust.{name}", f"{kind} or table", unit, None, low, high,
          example={"dist": "integers", "low": 0, "high": 1} if kind == "integer"
          else {"dist": "uniform", "low": round(low / 9.0, 2), "high": round(high / 9.0, 2)},
          meaning=f"{what[0].upper()}{what[1:]}: a value, or a distribution table (no parameter "
                  "named: the plant's default set).")
      for name, (kind, unit, low, high, what) in ROBUST_PARAMETERS.items()),
    Key("robust.PARAM.dist", "string", choices=("fixed", "uniform", "normal", "integers"),
        required=True, meaning="The distribution (integers: integer parameters only, which take no "
        "uniform or normal)."),
    Key("robust.PARAM.value", "float", example=0.0, kinds=("fixed",), required=True,
        bound="the parameter's range",
        meaning="The value of every run."),
    Key("robust.PARAM.low", "float", example=0.0, kinds=("uniform", "integers"), required=True,
        bound="the parameter's range; ≤ high", meaning="Lower end (included)."),
    Key("robust.PARAM.high", "float", example=0.0, kinds=("uniform", "integers"), required=True,
        bound="the parameter's range", meaning="Upper end (included)."),
    Key("robust.PARAM.mean", "float", example=0.0, kinds=("normal",), required=True,
        bound="the parameter's range",
        meaning="Mean (a draw is clipped to the parameter's range)."),
    Key("robust.PARAM.std", "float", example=0.05, kinds=("normal",), required=True, low=0.0,
        bound="≤ the range's width", meaning="Standard deviation."),
)

STAGE_KEYS: tuple[Key, ...] = (*_TUNING, *PLANT_KEYS, *_BUILD, *_ROBUST)
