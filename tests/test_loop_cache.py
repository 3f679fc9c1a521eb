"""The disk cache of the loop's CasADi functions and the compiled reference table.

A fresh process that finds its loop's functions in the cache must run the same loop: the
same C text (so the same library), the same trajectory to the last bit; a broken entry is
rebuilt; the compiled reference table equals the VM's map of the same function.
"""

from __future__ import annotations

import numpy as np
import pytest

from vdva_design.design import paper_design
from vdva_design.scenarios.parse import get_scenario
from vdva_design.sim import closed_loop as closedloop
from vdva_design.sim import loop_cache
from vdva_design.sim.closed_loop import closed_loop
from vdva_design.sim.compiler import c_source, find_compiler
from vdva_design.sim.simulate import simulate


def _fresh(monkeypatch, tmp_path):
    """A process that has built nothing yet: an empty cache folder, an empty memo."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.delenv("VDVA_NO_FUNCTION_CACHE", raising=False)
    monkeypatch.setattr(closedloop, "_MEMO", {})


def test_a_cached_loop_is_the_loop_it_was_built_as(tmp_path, monkeypatch):
    _fresh(monkeypatch, tmp_path)
    s = get_scenario("paper-1-disturbed", duration=0.2)
    built = closed_loop(paper_design(), s, backend="vm")
    entries = list(loop_cache.function_cache_dir().glob("loop-*.casadi"))
    assert len(entries) == 1
    monkeypatch.setattr(closedloop, "_MEMO", {})
    calls = []
    monkeypatch.setattr(closedloop, "step_function", lambda *a, **k: calls.append(a))
    again = closed_loop(paper_design(), s, backend="vm")       # from the disk: nothing built
    assert calls == []
    assert c_source(again.step, None, again.references) == c_source(built.step, None, built.references)
    t = np.arange(201) * again.period
    np.testing.assert_array_equal(again.reference_table(t), built.reference_table(t))


def test_a_broken_entry_is_rebuilt(tmp_path, monkeypatch):
    _fresh(monkeypatch, tmp_path)
    s = get_scenario("paper-1", duration=0.05)
    closed_loop(paper_design(), s, backend="vm")
    (entry,) = loop_cache.function_cache_dir().glob("loop-*.casadi")
    entry.write_text("not a CasADi function")
    monkeypatch.setattr(closedloop, "_MEMO", {})
    loop = closed_loop(paper_design(), s, backend="vm")
    assert loop.nx == 28
    assert loop_cache._read(entry) is not None                   # written anew, whole


def test_the_cache_can_be_turned_off(tmp_path, monkeypatch):
    _fresh(monkeypatch, tmp_path)
    monkeypatch.setenv("VDVA_NO_FUNCTION_CACHE", "1")
    closed_loop(paper_design(), get_scenario("paper-1", duration=0.05), backend="vm")
    assert not loop_cache.function_cache_dir().exists()


def test_the_code_is_part_of_the_key(monkeypatch):
    key = ("a structure",)
    first = loop_cache._entry(key)
    monkeypatch.setattr(loop_cache, "code_version", lambda: "other code")
    assert loop_cache._entry(key) != first


@pytest.mark.parametrize("mode", ["continuous", "sampled"])
def test_the_compiled_reference_table_is_the_vm_map(mode):
    if find_compiler() is None:
        pytest.skip("no C compiler")
    s = get_scenario("paper-2.4")          # Bézier segments and a yaw reference: every branch
    loop = closed_loop(paper_design(), s, mode)
    assert loop.backend == "c" and loop._table_c is not None
    t = np.arange(round(s.duration / loop.period) + 1) * loop.period
    vm = np.asarray(loop.references.map(t.size)(t[None, :])).T
    np.testing.assert_array_equal(loop._table_c(t), vm)


def test_simulate_starts_where_the_sympy_references_start():
    """The initial pose read from the loop's table is the SymPy references' at t = 0."""
    for name in ("paper-1", "paper-2.4"):
        s = get_scenario(name, duration=0.01)
        res = simulate(paper_design(), s)
        np.testing.assert_array_equal(res.state[0], s.initial_state())
