"""Shared helpers of the code-generation tests: tools, seeded envelope inputs, the reference."""

from __future__ import annotations

import os
import shutil

import numpy as np
import pytest

#: Relative error bound of the C step against the CasADi reference step, per precision:
#: |c − ref| ≤ TOL · max(1, |ref|), element by element; for the rotor forces, a sum of
#: the wrench with factors up to 1/(4d) ≈ 16, |ref| is the sum of the magnitudes of its
#: terms (see :func:`force_scale`), the scale of a floating-point sum.
TOL = {"double": 1e-12, "float": 1e-4}
#: PIL, the run with the state carried, as in flight: both builds start from rest and feed their
#: own state back, so the last-bit differences of the two libm's (newlib's, the host's) are
#: integrated by the absorbers (undamped oscillators: the internal model) and the command
#: filter, with no plant to close the loop on the replayed inputs. Measured: identical for
#: the first 7,436 steps, then 1.7e-5 of full scale (8e-5 N·m on τ_θ).
CARRIED_RTOL = 1e-3


def in_ci() -> bool:
    """Whether the ``CI`` environment variable is set (to anything but "", 0, false, no).

    In CI the tool-dependent tests must run: a missing tool fails them instead of skipping.
    """
    return os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no")


def require_tool(name: str, *, ci: bool = True) -> str:
    """Path of ``name``; skip the test without it, or fail when in CI (:func:`in_ci`, and ``ci``)."""
    path = shutil.which(name)
    if path is None:
        message = f"{name} not found on PATH"
        if ci and in_ci():
            pytest.fail(f"{message} (CI is set: tool-dependent tests must run)")
        pytest.skip(message)
    return path


def envelope_inputs(rng: np.random.Generator, n: int, nxi: int, tilt: float = 1.2):
    """``n`` seeded (y, r, xi) across the flight envelope (rows), SI units.

    Setpoints anywhere (±10 m, ±3 m/s, ±4 m/s², any yaw). The deviations from them
    come in three equal groups scaled by 0.0003, 0.03 and 1: at full scale position
    errors ±3 m, velocities ±4 m/s, roll/pitch ±tilt (every tenth sample to ±1.5 rad,
    past the tilt limit), yaw error ±1 rad, rates ±6 rad/s, absorber and filter states
    ±1. So the nominal law, the thrust floor, the tilt guards and the saturations are
    all visited.
    """
    scale = np.array([3e-4, 0.03, 1.0])[np.arange(n) % 3][:, None]
    y = np.empty((n, 12))
    r = np.empty((n, 12))
    r[:, [0, 3, 6]] = rng.uniform(-10, 10, (n, 3))
    r[:, [1, 4, 7]] = rng.uniform(-3, 3, (n, 3))
    r[:, [2, 5, 8]] = rng.uniform(-4, 4, (n, 3)) * scale
    r[:, 9] = rng.uniform(-np.pi, np.pi, n)
    r[:, 10] = rng.uniform(-1, 1, n)
    r[:, 11] = rng.uniform(-2, 2, n) * scale[:, 0]
    y[:, :3] = r[:, [0, 3, 6]] + rng.uniform(-3, 3, (n, 3)) * scale
    y[:, 3:5] = rng.uniform(-tilt, tilt, (n, 2)) * scale
    wide = rng.random(n) < 0.1
    y[wide, 3:5] = rng.uniform(-1.5, 1.5, (int(wide.sum()), 2))
    y[:, 5] = r[:, 9] + rng.uniform(-1, 1, n) * scale[:, 0]
    y[:, 6:9] = r[:, [1, 4, 7]] + rng.uniform(-4, 4, (n, 3)) * scale
    y[:, 9:12] = rng.uniform(-6, 6, (n, 3)) * scale
    y[:, 11] += r[:, 10]
    xi = rng.uniform(-1, 1, (n, nxi)) * scale
    return y, r, xi


def reference(fn, Y, R, XI, p):
    """The CasADi step on every row: (out, xi_next, status, forces) as (n, ·) arrays."""
    n = len(Y)
    res = fn.map(n)(Y.T, R.T, XI.T, np.tile(np.asarray(p, float)[:, None], (1, n)))
    res = [np.array(a).T for a in res]
    forces = res[3] if len(res) > 3 else np.zeros((n, 0))
    return res[0], res[1].reshape(n, -1), res[2].ravel().astype(np.int64), forces


def float_input_sensitivity(fn, inputs, p, rng: np.random.Generator, draws: int = 4):
    """Per row and entry, the largest change of each output of the reference step ``fn`` (its
    map over the rows) when every input moves by one float ulp (``draws`` random directions):
    what the float rounding of the inputs alone does to the law there. ``inputs``: the rows
    (Y, R, XI, …) already rounded to float; ``p``: the parameter vector. Where the law is
    ill-conditioned (a division by a small denominator, a clamp's edge) a float step may
    differ from the reference by about this much however exactly it computes, so a float
    tolerance may add a few times it (the C's own roundings are of the same size)."""
    n = len(inputs[0])
    ref_fn = fn.map(n)
    params = np.tile(np.asarray(p, float)[:, None], (1, n))
    base = [np.array(a).T for a in ref_fn(*(a.T for a in inputs), params)]
    worst = [np.zeros_like(b) for b in base]
    for _ in range(draws):
        moved = []
        for a in inputs:
            f = a.astype(np.float32)
            up = np.nextafter(f, np.float32(np.inf)).astype(np.float64)
            down = np.nextafter(f, np.float32(-np.inf)).astype(np.float64)
            moved.append(np.where(rng.random(a.shape) < 0.5, up, down))
        got = [np.array(a).T for a in ref_fn(*(a.T for a in moved), params)]
        worst = [np.fmax(w, np.nan_to_num(np.abs(g - b))) for w, g, b in zip(worst, got, base, strict=True)]
    return worst


def force_scale(wrench, arm_length, drag_coefficient):
    """Σ_j |M⁻¹_ij w_j| for each rotor force F_i = Σ_j M⁻¹_ij w_j of Eq. 1, rows of ``wrench``."""
    w = np.abs(np.atleast_2d(wrench))
    a, b = 0.5 / arm_length, 0.25 / drag_coefficient
    q = 0.25 * w[:, 0]
    return np.column_stack([q + a * w[:, 2] + b * w[:, 3], q + a * w[:, 1] + b * w[:, 3],
                            q + a * w[:, 2] + b * w[:, 3], q + a * w[:, 1] + b * w[:, 3]])


def rel_err(got, want, scale=None) -> float:
    """max |got − want| / max(1, |scale|) over all entries (``scale`` defaults to ``want``)."""
    got, want = np.asarray(got, float), np.asarray(want, float)
    if got.size == 0:
        return 0.0
    scale = want if scale is None else np.asarray(scale, float)
    return float(np.max(np.abs(got - want) / np.maximum(1.0, np.abs(scale))))
