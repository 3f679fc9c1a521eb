"""The paper's scenarios (Section 4) as presets: :data:`PRESETS`.

Every choice the paper leaves open (timings, phases, noise seed) is a named field of
the :class:`~vdva_design.scenarios.scenario.Scenario`; see DESIGN.md, "Gaps and errata".
"""

from __future__ import annotations

import math
from dataclasses import replace

from vdva_design.scenarios.moving import Ramp
from vdva_design.scenarios.references import AxisReference, Bezier, Constant, Cosine, Lissajous
from vdva_design.scenarios.scenario import Disturbance, ExpectedFailure, Noise, Scenario

__all__ = [
    "PRESETS",
]


# --------------------------------------------------------------------------- presets

#: Scenario 1 timings the paper leaves vague ("in 10 and 15 s", "near 19 s"):
#: z rises on [1, 7] s; x reaches 5 m at 10 s and y 6 m at 15 s, both starting
#: at 7 s; ψ goes 0.5 → 0 on [7, 6π] s, where 0.5 cos(0.25 t) = 0, then Eq. 21.
_S1_YAW_SWITCH = 6.0 * math.pi


def _scenario_1(name: str, disturbed: bool) -> Scenario:
    refs = (
        AxisReference("x", (Bezier(0.0, 5.0, 7.0, 10.0),)),
        AxisReference("y", (Bezier(0.0, 6.0, 7.0, 15.0),)),
        AxisReference("z", (Bezier(0.0, 10.0, 1.0, 7.0),)),
        AxisReference("psi", (Bezier(0.5, 0.0, 7.0, _S1_YAW_SWITCH),
                              Cosine(0.5, 0.25, start=_S1_YAW_SWITCH))),
    )
    dist = ()
    if disturbed:   # Section 4.1; forces from t > 20 s (DESIGN.md)
        dist = (Disturbance("x", 1.0, 5.0, 20.0), Disturbance("y", 1.0, 5.0, 20.0),
                Disturbance("z", 1.0, 20.0, 20.0), Disturbance("phi", 0.3, 100.0, 5.0),
                Disturbance("theta", 0.3, 80.0, 20.0), Disturbance("psi", 1.0, 30.0, 16.0))
    desc = ("Scenario 1 (Section 4.1): hover, " +
            ("with the harmonic forces and torques of Figs. 6–7" if disturbed
             else "no disturbance (Figs. 3–5)"))
    return Scenario(name=name, description=desc, design="paper", references=refs,
                    disturbances=dist)


_S2_DISTURBANCES = (   # Section 4.2.2
    Disturbance("x", 0.5, 5.0, 20.0), Disturbance("y", 0.5, 5.0, 20.0),
    Disturbance("z", 1.0, 10.0, 20.0), Disturbance("phi", 0.3, 30.0, 5.0),
    Disturbance("theta", 0.5, 50.0, 20.0), Disturbance("psi", 1.0, 40.0, 16.0),
)


#: Section 4.2's gains, flown as published, fall short of the separation the check requires.
_S2_SEPARATION = ExpectedFailure(
    match="time-scale separation of attitude over position loops",
    reason="the paper's Section 4.2 gains, flown as published to reproduce Figs. 8–19: their "
           "attitude loops are not 5 times faster than the position loops; `vdva design "
           "paper-2 --method optimal` gives a design that meets it")


#: The rigid-body flight of a disturbed scenario-2 case diverges even undisturbed (the rigid
#: body's counterfactual flight): the published gains and trajectory, not the disturbances.
_S2_RIGID = {
    3: ExpectedFailure(
        match="Without any disturbance the same flight diverges too",
        reason="the paper's Lissajous trajectory as published: at its start (t = 3π s) the reference "
               "velocity jumps and the attitude loops ask for about 46 N·m, beyond the stated 5 N·m "
               "limit and far beyond the ≈ 1.2 N·m the rotors give (l·m g/2); the rigid body flips "
               "even undisturbed, with the paper's gains as with `--method optimal` (the paper flew "
               "Eq. 3, whose torques have no limit)"),
    4: ExpectedFailure(
        match="Without any disturbance the same flight diverges too",
        reason="the paper's Eq. 23 angle noise as published (Γ = 0.25 rad): it drives every torque to "
               "the stated 5 N·m limit from the first step, far beyond what the rotors give (≈ 1.2 N·m "
               "of roll and pitch, 0.15 N·m of yaw), and the rigid body flips within 0.2 s even "
               "undisturbed (the paper flew Eq. 3, whose torques have no limit)"),
}


def _scenario_2(case: int) -> Scenario:
    refs = (
        AxisReference("x", (Constant(0.0), Lissajous(component="cos"))),
        AxisReference("y", (Constant(0.0), Lissajous(component="sin"))),
        AxisReference("z", (Bezier(0.0, 10.0, 1.0, 7.0),)),
        AxisReference("psi", (Bezier(0.0, 0.72, 1.0, 7.0),)),
    )
    text = {1: "unperturbed (Figs. 8–10)", 2: "disturbed, absorbers off (Figs. 11–13)",
            3: "disturbed, absorbers on (Figs. 14–18)",
            4: "disturbed, absorbers on, noisy angles, Eq. 23 (Fig. 19)"}[case]
    return Scenario(name=f"paper-2.{case}",
                    description="Scenario 2 (Section 4.2), Lissajous tracking, "
                                f"case 2.{case}: {text}",
                    design="paper-2", absorbers=case != 2, references=refs,
                    disturbances=() if case == 1 else _S2_DISTURBANCES,
                    noise=Noise() if case == 4 else None,
                    expected_failures=(_S2_SEPARATION, *([_S2_RIGID[case]] if case in _S2_RIGID else [])))


#: The moving-frequency hover (issue 13): from 25 s every disturbance frequency of Scenario 1
#: ramps at ±20 %/s between ±30 % of its nominal value (up first, a triangle), to 45 s.
_MOVING_RAMP = Ramp(start=25.0, rate=0.2, range=0.3, bounce=True, stop=45.0)


def _scenario_1_moving() -> Scenario:
    base = _scenario_1("paper-1-moving", True)
    dist = tuple(replace(d, frequency=_MOVING_RAMP) for d in base.disturbances)
    return replace(base, disturbances=dist, duration=45.0, metrics_window=(25.0, 45.0),
                   description="Scenario 1 disturbed (Section 4.1), every disturbance "
                   "frequency ramping ±20 %/s over ±30 % from 25 s")


#: Built-in scenarios by name.
PRESETS: dict[str, Scenario] = {
    "paper-1": _scenario_1("paper-1", False),
    "paper-1-disturbed": _scenario_1("paper-1-disturbed", True),
    "paper-1-moving": _scenario_1_moving(),
    **{f"paper-2.{k}": _scenario_2(k) for k in (1, 2, 3, 4)},
}
