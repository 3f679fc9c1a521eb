"""The design-time rigid-body flights: each disturbed scenario flown on the rigid body, with its cause.

Eq. 3 is the model the controller inverts; the rigid body (:mod:`vdva_design.sim.rigid_body`) is
what a vehicle is: rotors that give no negative force, a motor lag, the angle convention.
:func:`rigid_body_flights` flies every disturbed scenario given on it, so the verdict does not
rest on Eq. 3 alone:

- the plant is the scenario's own ``[plant]`` table when it declares the rigid body (its
  motor lag, its parameter errors), else the rigid body with the design's parameters and
  the vehicle's motor lag (as :mod:`~vdva_design.pipeline.plant_comparison` flies it);
- the mode is the build's: ``sampled`` for moving absorbers, else ``continuous``;
- each disturbance is checked against the actuators' authority first
  (:func:`~vdva_design.analysis.authority.authority_check`). One beyond it is an *expected*
  failure (:meth:`RigidCheck.expected_failures`: no controller holds it); the flight then
  tests the design with it scaled within the authority
  (:func:`~vdva_design.analysis.authority.within_authority`);
- a flight that diverges is a *design* failure (:meth:`RigidCheck.failures`), one line with
  its cause: Eq. 1's first negative or saturated rotor force, the wrench asked for there and
  the disturbances acting (:mod:`~vdva_design.pipeline.rotor_limits`), and what two
  counterfactual flights on the same plant say: without any disturbance (then a divergence
  is the loop's own instability on this plant) and, when that holds, with each disturbance
  alone (the one that drives it);
- a flight that completes gives the attenuation at each tuned frequency (every absorber's
  Ω) against the absorbers-off run on the rigid body, or on Eq. 3 when that one diverges
  (named so: :attr:`RigidFlight.baseline_plant`).

The flights reuse the compiled loop of the build's runs when the plant's structure is the same
(:func:`vdva_design.sim.closed_loop.loop_key`), and the build's own outcome of a scenario that
already flew the rigid body (``outcomes``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace

from vdva_design.analysis.authority import AuthorityCheck, authority_check, within_authority
from vdva_design.design import AXES, Design
from vdva_design.fileio import json_number
from vdva_design.pipeline.comparison_section import cite_scenario
from vdva_design.pipeline.rotor_limits import RotorLimit, first_rotor_limit
from vdva_design.pipeline.scenario_run import ScenarioOutcome, run_scenario
from vdva_design.scenarios.plant import PlantSpec
from vdva_design.scenarios.scenario import Scenario
from vdva_design.sim.metrics import compute_metrics
from vdva_design.sim.plant_functions import rigid_body_parameters
from vdva_design.sim.simulate import SimulationError, simulate
from vdva_design.tuning.resolve import ResolvedDesign, resolve_scenario

__all__ = ["COUNTERFACTUAL_EXTRA", "RigidCheck", "RigidFlight", "flight_mode", "rigid_body_flights",
           "rigid_plant"]

#: How long a counterfactual flight goes on past the stop it explains, s.
COUNTERFACTUAL_EXTRA = 1.0


def rigid_plant(scenario: Scenario) -> tuple[PlantSpec, str]:
    """The rigid body ``scenario`` is checked on, and where it comes from (a phrase)."""
    if scenario.plant is not None and scenario.plant.model == "rigid-body":
        return scenario.plant, "its [plant] table"
    return PlantSpec("rigid-body"), "the design's parameters"


def flight_mode(design: Design) -> str:
    """The build's mode: moving absorbers (``source = "rotor"``) fly the discrete step."""
    return "sampled" if design.adaptive_absorbers() else "continuous"


@dataclass(frozen=True)
class RigidFlight:
    """One disturbed scenario on the rigid body.

    Attributes
    ----------
    scenario : str
        The scenario given.
    flown : str
        The scenario flown, as the report cites it (its disturbances beyond authority scaled,
        said in words: :func:`~vdva_design.pipeline.comparison_section.cite_scenario`).
    mode : str
    plant : PlantSpec
    plant_source : str
        "its [plant] table" or "the design's parameters".
    motor_time_constant : float
        The rotors' lag on that plant, s.
    authority : AuthorityCheck
        The given scenario's disturbances against the actuators.
    completed : bool
    stop_time : float or None
        When it diverged, s.
    error : str
        The simulator's reason ("" if it completed).
    limit : RotorLimit or None
        Eq. 1's first force outside [0, F_max] on the flight (it may complete with one).
    limit_text : str
        That, in one line, with the disturbances acting then.
    undisturbed : float or None
        Diverged only: where the same flight with every disturbance at zero stopped, s
        (``inf``: it held to the end).
    drivers : tuple of str
        Diverged only: the disturbances that alone diverge it by the stop plus
        :data:`COUNTERFACTUAL_EXTRA` (flown only when the undisturbed flight held that long),
        in words.
    attenuation : dict
        Completed only: axis → {tuned Ω (rad/s): dB or None (no disturbance there over the
        window, or no baseline)}.
    baseline_plant : str or None
        The plant of the absorbers-off run the attenuation is against.
    baseline_error : str
        Why the rigid-body absorbers-off run stopped ("" if it did not).
    seconds : float
        Wall time of this scenario's flights, s.
    """

    scenario: str
    flown: str
    mode: str
    plant: PlantSpec
    plant_source: str
    motor_time_constant: float
    authority: AuthorityCheck
    completed: bool
    stop_time: float | None = None
    error: str = ""
    limit: RotorLimit | None = None
    limit_text: str = ""
    undisturbed: float | None = None
    drivers: tuple[str, ...] = ()
    attenuation: dict[str, dict[float, float | None]] = field(default_factory=dict)
    baseline_plant: str | None = None
    baseline_error: str = ""
    seconds: float = 0.0

    def attenuation_floor(self) -> float | None:
        """The least attenuation at any tuned frequency, dB (None: none measured)."""
        vals = [db for per in self.attenuation.values() for db in per.values() if db is not None]
        return min(vals) if vals else None

    def where(self) -> str:
        """``scenario X on the rigid-body plant (its [plant] table, τ_m = 10 ms, continuous)``."""
        scaled = "" if self.flown == f"`{self.scenario}`" else f", flown as {self.flown}"
        return (f"scenario {self.scenario} on the rigid-body plant ({self.plant_source}, "
                f"τ_m = {1e3 * self.motor_time_constant:.3g} ms, {self.mode}{scaled})")

    def cause(self) -> str:
        """Why it diverged, in one line ("" if it completed)."""
        if self.completed:
            return ""
        what = ("the vehicle flips (tilt past ±π/2)" if self.error.startswith("tilt")
                else f"it stops ({self.error})")
        text = [f"{what} at t = {self.stop_time:.4g} s."]
        text.append(self.limit_text or "Eq. 1 never asked a rotor for a force outside [0, F_max] "
                    "before it: not the rotors' authority.")
        if self.undisturbed is not None and math.isfinite(self.undisturbed):
            sooner = ("; " + "; ".join(self.drivers) + (" alone sets" if len(self.drivers) == 1
                                                       else ", each alone, set") + " it off sooner"
                      if self.drivers else "")
            text.append(f"Without any disturbance the same flight diverges too (at "
                        f"{self.undisturbed:.4g} s): the closed loop is unstable on this plant, "
                        f"not short of authority{sooner}.")
        elif self.drivers:
            text.append("Without its disturbances the flight holds; " + "; ".join(self.drivers)
                        + (" alone diverges it" if len(self.drivers) == 1 else ", each alone, diverge it")
                        + ", within the actuators' authority: a failure of the design on this plant.")
        elif self.undisturbed is not None:
            text.append("Without its disturbances, and with any one alone, the flight holds: "
                        "together they ask the rotors for more than they give.")
        return " ".join(text)

    def failure(self) -> str | None:
        """The verdict's line when it diverged, else None."""
        return None if self.completed else f"{self.where()}: {self.cause()}"


@dataclass(frozen=True)
class RigidCheck:
    """Every disturbed scenario's rigid-body flight (:func:`rigid_body_flights`)."""

    flights: tuple[RigidFlight, ...]

    def failures(self) -> list[str]:
        """One line per flight that diverged: a design failure, with its cause."""
        return [f.failure() for f in self.flights if not f.completed]

    def expected_failures(self) -> list[str]:
        """One line per disturbance no controller can hold (the actuators' authority)."""
        return [line for f in self.flights for line in f.authority.expected_failures()]

    def warnings(self) -> list[str]:
        """Flights that completed with a rotor clipped; disturbances that may clip together."""
        out = [f"{f.where()}: completes, but {f.limit_text}"
               for f in self.flights if f.completed and f.limit is not None]
        return out + [w for f in self.flights for w in f.authority.warnings()]

    def attenuation_floor(self) -> float | None:
        """The least attenuation at any tuned frequency over the completed flights, dB."""
        vals = [v for f in self.flights if (v := f.attenuation_floor()) is not None]
        return min(vals) if vals else None

    def holds(self, target_db: float) -> bool:
        """Every flight completes and every tuned frequency measured is attenuated ≥ ``target_db``."""
        floor = self.attenuation_floor()
        return not self.failures() and (floor is None or floor >= target_db)


def rigid_body_flights(resolved: ResolvedDesign, scenarios: Sequence[Scenario], *,
                       outcomes: Mapping[str, ScenarioOutcome] | None = None,
                       mode: str | None = None,
                       progress: Callable[[str], None] = lambda msg: None) -> RigidCheck:
    """Fly each disturbed scenario of ``scenarios`` on the rigid body (module notes).

    Parameters
    ----------
    resolved : ResolvedDesign
        The CONFIG's design; each scenario runs the design it resolves to
        (:func:`~vdva_design.tuning.resolve.resolve_scenario`).
    scenarios : sequence of Scenario
        As the build has them (:func:`~vdva_design.scenarios.parse.get_scenario` with the
        CONFIG: its ``[plant]`` table applied). Those without disturbances, or that remove
        the absorbers, are not flown.
    outcomes : mapping, optional
        The build's :class:`~vdva_design.pipeline.scenario_run.ScenarioOutcome` per scenario
        name: a run that already flew the rigid body in the same mode is used, not flown again.
    mode : {"continuous", "sampled"}, optional
        Default: the build's (:func:`flight_mode`).
    progress : callable
        One line per scenario, with its wall time.
    """
    flights = []
    for scenario in scenarios:
        if not scenario.absorbers or not any(d.amplitude for d in scenario.disturbances):
            continue
        t0 = time.perf_counter()
        sresolved = resolve_scenario(scenario, resolved)
        flight = _fly(sresolved, scenario, mode or flight_mode(sresolved.design),
                      (outcomes or {}).get(scenario.name))
        flights.append(replace(flight, seconds=time.perf_counter() - t0))
        progress(f"  {scenario.name} on the rigid body: "
                 f"{'completes' if flight.completed else 'diverges'} "
                 f"({time.perf_counter() - t0:.1f} s)")
    return RigidCheck(flights=tuple(flights))


def _fly(sresolved: ResolvedDesign, scenario: Scenario, mode: str,
         outcome: ScenarioOutcome | None) -> RigidFlight:
    design = sresolved.design
    spec, source = rigid_plant(scenario)
    params = rigid_body_parameters(design, spec)
    f_max = params.thrust_coefficient * params.rotor_speed_max**2
    authority = authority_check(design, scenario)
    flown = replace(within_authority(design, scenario) or scenario, plant=spec)
    if not (outcome is not None and outcome.mode == mode and flown.disturbances == scenario.disturbances
            and outcome.result.plant == spec):
        outcome = run_scenario(sresolved, flown, mode, failures=[])
    run = outcome.result
    limit = first_rotor_limit(design, run.t, run.inputs, f_max)
    common = {"scenario": scenario.name, "flown": cite_scenario(flown, scenario), "mode": mode, "plant": spec,
              "plant_source": source, "motor_time_constant": params.motor_time_constant,
              "authority": authority, "limit": limit,
              "limit_text": "" if limit is None else limit.text(design, flown)}
    if outcome.error is not None:
        stop = float(outcome.error.time)
        undisturbed, drivers = _counterfactuals(design, flown, mode, stop)
        return RigidFlight(completed=False, stop_time=stop, error=outcome.error.reason,
                           undisturbed=undisturbed, drivers=drivers, **common)
    baseline, plant_of = outcome.baseline, "rigid-body"
    if baseline is None and outcome.baseline_error is not None:      # Eq. 3's absorbers-off run
        try:
            baseline = simulate(design, replace(flown, absorbers=False, plant=PlantSpec("ideal")), mode)
            plant_of = "ideal"
        except SimulationError:
            baseline = None
    metrics = compute_metrics(run, baseline=baseline) if baseline is not None else None
    attenuation = {a: {float(ab.omega): (None if metrics is None else
                                         json_number(metrics.axes[a].attenuation_db.get(float(ab.omega))))
                       for ab in design.axes[a].absorbers} for a in AXES if design.axes[a].absorbers}
    return RigidFlight(completed=True, attenuation=attenuation,
                       baseline_plant=None if baseline is None else plant_of,
                       baseline_error="" if outcome.baseline_error is None
                       else outcome.baseline_error.reason, **common)





def _counterfactuals(design: Design, flown: Scenario, mode: str,
                     stop: float) -> tuple[float, tuple[str, ...]]:
    """(where the undisturbed flight stopped, ``inf`` if it held to the end; the disturbances
    that alone diverge it by ``stop`` + :data:`COUNTERFACTUAL_EXTRA`, in words).

    The undisturbed flight goes the whole scenario (the manoeuvre alone may set off an
    instability later); each single-disturbance flight goes to ``stop`` +
    :data:`COUNTERFACTUAL_EXTRA` only, and only when the undisturbed one held that long. The
    disturbances are set to zero amplitude, not removed, so every flight is the same compiled
    loop (the amplitudes are runtime parameters).
    """
    def stops(keep: int | None, duration: float) -> float:
        dist = tuple(d if k == keep else replace(d, amplitude=0.0)
                     for k, d in enumerate(flown.disturbances))
        try:
            simulate(design, replace(flown, disturbances=dist, duration=duration,
                                     metrics_window=None), mode)
            return math.inf
        except SimulationError as exc:
            return float(exc.time)

    undisturbed = stops(None, flown.duration)
    until = min(flown.duration, stop + COUNTERFACTUAL_EXTRA)
    if undisturbed <= until:
        return undisturbed, ()
    entries = authority_check(design, flown).entries
    drivers = tuple(e.describe() for e in entries if e.amplitude > 0 and e.disturbance.start < stop
                    and math.isfinite(stops(e.index, until)))
    return undisturbed, drivers
