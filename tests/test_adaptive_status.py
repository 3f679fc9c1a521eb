"""Every status bit of a run reaches ``metrics.json`` and the verdict (issue 24): how often and
when each bit was set, and an estimator unlocked over the metrics window fails the run."""

from __future__ import annotations

from dataclasses import replace

from vdva_design.design import paper_design
from vdva_design.model.status_word import HELD_STATUS_BIT, UNLOCKED_STATUS_BIT
from vdva_design.scenarios.scenario import Disturbance, Scenario
from vdva_design.sim.metrics import UNLOCKED_WINDOW_MAX, compute_metrics, status_window_findings
from vdva_design.sim.simulate import simulate


def _z_estimated():
    d = paper_design()
    z = d.axes["z"]
    return d.with_axes({**d.axes, "z": replace(z, absorbers=tuple(
        replace(ab, source="estimate", omega_min=0.7 * ab.omega, omega_max=1.3 * ab.omega)
        for ab in z.absorbers))})


def test_metrics_json_carries_every_status_bit_with_its_share_of_the_window():
    """On main ``metrics.json`` had only the bits' messages (``controller_status``): nothing
    said that the not-locked bit was set during the whole metrics window."""
    design = _z_estimated()
    # held (no force) until 2 s, then a force beyond the declared range [14, 26] rad/s: the
    # estimate goes to its clamp and never locks (the 2x estimate of issue 24's run)
    s = Scenario(name="z-out", duration=3.0, metrics_window=(1.0, 3.0),
                 disturbances=(Disturbance("z", 1.0, 40.0, start=2.0),))
    m = compute_metrics(simulate(design, s, "sampled")).to_dict()
    bits = m["status_bits"]
    held, unlocked = bits["frequency_held"], bits["frequency_unlocked"]
    assert held["bit"] == HELD_STATUS_BIT and unlocked["bit"] == UNLOCKED_STATUS_BIT
    assert not unlocked["fault"] and unlocked["first_s"] == 0.0 and unlocked["at_end"]
    assert 0.45 <= held["window_fraction"] < 1.0 and held["last_s"] >= 2.0
    assert unlocked["window_fraction"] > UNLOCKED_WINDOW_MAX
    (line,) = status_window_findings(bits)
    assert "not locked" in line and "of the time" in line


def test_a_window_locked_at_times_is_not_a_finding():
    """On a 20 %/s ramp a well-following estimator is off its lock test most of the time."""
    assert status_window_findings({"frequency_unlocked": {"window_fraction": 0.98}}) == []
    assert status_window_findings({}) == []
