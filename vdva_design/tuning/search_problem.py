"""The constrained programme behind :mod:`vdva_design.tuning.search`: decision vector,
objective, constraints and their scaling.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
from scipy.optimize import minimize
from scipy.stats import qmc

from vdva_design.analysis.peak_effort import peak_effort
from vdva_design.tuning.cascade import DECAY_KEPT_MIN, sampled_decay

__all__ = [
]

#: The kept-decay rule of :mod:`vdva_design.tuning.cascade` (:func:`~vdva_design.tuning.cascade.
#: keeps_decay`): sampled at the controller rate, without and with the motor lag, a loop keeps
#: at least this fraction of its continuous decay rate α.
_KEPT = DECAY_KEPT_MIN


class _Problem:
    """The programme in scaled units: s = ω_ref·σ, variables (α, a_1, c_1, …, [ζ])."""

    def __init__(self, design, axis, cmap, beta0_min, beta1_max, effort_max, damping_min, w,
                 ref=None, pole_max=None, pole_min=None, lag=None):
        self.design, self.axis, self.cmap = design, axis, cmap
        self.b0_min, self.b1_max, self.e_max, self.z_min, self.w = (
            beta0_min, beta1_max, effort_max, damping_min, w)
        self.M = cmap.inertia
        if ref is None:
            ref = (min(cmap.omegas) if cmap.n else
                   math.sqrt(design.axes[axis].beta0 / self.M))
        self.ref = ref
        self.r_max = None if pole_max is None else pole_max / ref   # scaled |pole| ceiling
        self.r_min = None if pole_min is None else pole_min / ref   # scaled |pole| floor
        self.lag = lag                                       # motor lag to hold, s (None: off)
        self.use_lag = False
        self.om = np.array(cmap.omegas) / self.ref          # scaled Ω_k
        self.m = cmap.n + 1                                  # quadratic factors
        self.evaluations = 0
        self.use_effort = False
        self.use_sampling = False
        order = 2 * cmap.n + 2
        self._companion = np.eye(order, k=-1)

    # ---- polynomial pieces (scaled) -------------------------------------------------
    def poly(self, x) -> np.ndarray:
        p = np.array([1.0])
        for i in range(self.m):
            p = np.convolve(p, [1.0, 2.0 * x[1 + 2 * i], x[2 + 2 * i]])
        return p

    def _q_parts(self, k: int):
        others = [o for j, o in enumerate(self.om) if j != k]
        return float(np.prod([o**2 - self.om[k] ** 2 for o in others])) if others else 1.0

    def gains_scaled(self, p) -> tuple[float, float, np.ndarray]:
        """(b0, a3, κ_k) in scaled units from p: b0 = p(0)/Q(0), κ_k = −p(jΩ_k)/(Ω_k² Q_k(jΩ_k))."""
        q0 = float(np.prod(self.om**2)) if self.cmap.n else 1.0
        kappa = np.array([-np.polyval(p, 1j * o).real / (o**2 * self._q_parts(k))
                          for k, o in enumerate(self.om)])
        return p[-1] / q0, p[1], kappa

    def theta(self, x) -> np.ndarray:
        """Gains (SI) of the scaled point ``x``: exact least squares on the affine map."""
        p = self.poly(x)
        n = len(p) - 1
        target = p[1:] * self.ref ** np.arange(1, n + 1)
        theta, _ = self.cmap.least_squares(target, lower=1e-12)
        return theta

    # ---- programme --------------------------------------------------------------------
    def objective(self, x) -> float:
        self.evaluations += 1
        zeta = x[-1] if self.z_var else 0.0
        return -((1 - self.w) * x[0] + self.w * zeta)

    @property
    def z_var(self) -> bool:
        return self.w > 0

    def constraints(self):
        m = self.m

        def ineq(x):
            alpha = x[0]
            a = x[1:1 + 2 * m:2]
            c = x[2:2 + 2 * m:2]
            out = [a - alpha, c - 2 * a * alpha + alpha**2, c]
            p = self.poly(x)
            b0, a3, kappa = self.gains_scaled(p)
            out.append(np.atleast_1d(b0 - 1e-9))          # β0 > 0, every k_a > 0 (m_a > 0)
            if self.cmap.n:
                out.append(kappa - 1e-9)
            if self.b0_min is not None:
                out.append(np.atleast_1d(b0 * self.ref**2 * self.M / self.b0_min - 1.0))
            if self.b1_max is not None:
                out.append(np.atleast_1d(1.0 - a3 * self.ref * self.M / self.b1_max))
            if self.z_min is not None:
                out.append(a**2 - self.z_min**2 * c)
            if self.r_max is not None:
                r = self.r_max
                out += [(r**2 - c) / r**2, (r - a) / r, (r**2 - 2 * a * r + c) / r**2]
            if self.r_min is not None:
                # both roots of s² + 2a s + c have |s| ≥ r iff c ≥ r² and c − 2ar + r² ≥ 0
                r = self.r_min
                out += [(c - r**2) / r**2, (c - 2 * a * r + r**2) / r**2]
            if self.z_var:
                out.append(a**2 - x[-1] ** 2 * c)
            if self.use_effort and self.e_max is not None:
                out.append(np.atleast_1d(1.0 - self.effort(self.theta(x)) / self.e_max))
            # the kept-decay rule on the SLSQP variable α (= x[0]·ref at the optimum)
            if self.use_sampling:
                out.append(np.atleast_1d(self.kept(self.theta(x)) / self.ref - _KEPT * alpha))
            if self.use_lag:
                out.append(np.atleast_1d(self.kept(self.theta(x), self.lag) / self.ref
                                         - _KEPT * alpha))
            return np.concatenate(out)

        cons = [{"type": "ineq", "fun": ineq}]
        if self.cmap.n:
            cons.append({"type": "eq", "fun": lambda x: np.array(
                [np.polyval(self.poly(x), 1j * o).imag / o for o in self.om])})
        return cons

    def kept(self, theta, lag: float | None = None) -> float:
        """Decay rate (1/s) of the loop sampled at the controller rate, with the motor
        ``lag`` (s) if given (:func:`vdva_design.tuning.cascade.sampled_decay`)."""
        trial = self.design.with_axes({**self.design.axes,
                                       self.axis: self.cmap.loop_of(np.maximum(theta, 1e-300))})
        return sampled_decay(trial, self.axis, lag)

    def keeps(self, theta, lag: float | None = None, slack: float = 1e-6) -> bool:
        """The kept-decay rule: :meth:`kept` ≥ ``DECAY_KEPT_MIN``·α(θ), to ``slack`` relative."""
        return self.kept(theta, lag) >= _KEPT * self.summary(theta)[0] * (1.0 - slack)

    def kept_active(self, theta, lag: float | None = None) -> bool:
        """The kept-decay rule holds with equality (to 1e-3 relative): it binds."""
        return self.kept(theta, lag) <= _KEPT * self.summary(theta)[0] * (1.0 + 1e-3)

    def effort(self, theta) -> float:
        trial = self.design.with_axes({**self.design.axes,
                                       self.axis: self.cmap.loop_of(np.maximum(theta, 1e-300))})
        return peak_effort(trial, self.axis, samples_per_period=20, max_horizon=5.0)

    def _solve(self, x0):
        maxiter = 60 if self.use_effort else 100 if self.use_lag else 200
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            return minimize(self.objective, x0, method="SLSQP", constraints=self.constraints(),
                            bounds=self._bounds(), options={"maxiter": maxiter, "ftol": 1e-12})

    def _bounds(self):
        big = 1e4 * max(1.0, float(np.max(self.om)) if self.cmap.n else 1.0)
        out = [(0.0, big)] + [(0.0, big), (0.0, big**2)] * self.m
        if self.z_var:
            out.append((0.0, 1.0))
        return out

    def _starts(self, count: int, seed: int) -> list[np.ndarray]:
        """Sobol points in (log a_i, log √c_i) over three decades around the Ω_k, and heuristics."""
        sob = qmc.Sobol(d=2 * self.m, scramble=True, seed=seed)
        u = sob.random_base2(max(2, math.ceil(math.log2(max(count, 2)))))[:count]
        hi = float(np.max(self.om)) if self.cmap.n else 1.0
        lo_l, hi_l = math.log(0.05), math.log(20.0 * hi)
        pts = []
        for row in u:
            a = np.exp(lo_l + (hi_l - lo_l) * row[0::2])
            r = np.exp(lo_l + (hi_l - lo_l) * row[1::2])
            pts.append(self._point(a, r**2))
        # heuristics: the starting design's poles, and every pair at its Ω (ζ = 1)
        start = self.cmap.polynomial(self.cmap.theta_of(self.design.axes[self.axis]))
        pts.append(self._from_poles(np.roots(start) / self.ref))
        ws = np.concatenate(([self.om.min() if self.cmap.n else 1.0], self.om))[:self.m]
        pts.append(self._point(ws, ws**2))
        return pts

    def _point(self, a, c) -> np.ndarray:
        alpha = float(np.min(np.where(a**2 >= c, a - np.sqrt(np.maximum(a**2 - c, 0)), a)))
        x = [max(alpha, 0.0)]
        for ai, ci in zip(a, c, strict=True):
            x += [ai, ci]
        if self.z_var:
            x.append(0.0)
        return np.array(x)

    def _from_poles(self, poles) -> np.ndarray:
        poles = sorted(poles, key=lambda p: (abs(p.imag) < 1e-12, p.real))
        a, c, used = [], [], [False] * len(poles)
        for i, p in enumerate(poles):
            if used[i]:
                continue
            used[i] = True
            j = next((j for j in range(len(poles)) if not used[j] and
                      (abs(poles[j] - np.conj(p)) < 1e-8 * (abs(p) + 1) or
                       (abs(p.imag) < 1e-12 and abs(poles[j].imag) < 1e-12))), None)
            q = poles[j] if j is not None else p
            if j is not None:
                used[j] = True
            a.append(-0.5 * (p + q).real)
            c.append((p * q).real)
        return self._point(np.abs(np.array(a)), np.abs(np.array(c)))

    def multistart(self, count: int, seed: int) -> tuple[np.ndarray, int]:
        pts = self._starts(count, seed)
        best = self._run(pts)
        n = len(pts)
        if self.e_max is not None and self.effort(self.theta(best)) > self.e_max:
            # The effort ceiling binds: re-solve with it, from the unconstrained optimum
            # and from the starting design.
            self.use_effort = True
            best = self._run([best, pts[-2]])
            n += 2
        if not self.keeps(self.theta(best), slack=0.0):
            # Sampled, the loop would lose more than the kept-decay rule allows (bounds
            # looser than the defaults): re-solve with the rule, from the optimum so far
            # and the starting design.
            self.use_sampling = True
            best = self._run([best, pts[-2], *pts[:2]])
            n += 4
        if self.lag is not None and not self.keeps(self.theta(best), self.lag, slack=0.0):
            # The loop would not keep its decay with the vehicle's motor lag: re-solve with
            # the kept-decay rule on the lagged sampled loop, from the optimum so far, the
            # starting design and the first two Sobol points.
            self.use_lag = True
            best = self._run([best, pts[-2], *pts[:2]])
            n += 4
        return best, n

    def _run(self, pts) -> np.ndarray:
        best_x, best_v = pts[0], -math.inf
        for x0 in pts:
            res = self._solve(x0)
            x = res.x
            if not np.all(np.isfinite(x)):
                continue
            value = self._value(self.theta(x))
            if value > best_v:
                best_x, best_v = x, value
        return best_x

    # ---- true objective on gains ------------------------------------------------------
    def summary(self, theta) -> tuple[float, float]:
        self._companion[0] = -self.cmap.coefficients(theta)
        poles = np.linalg.eigvals(self._companion)
        mags = np.maximum(np.abs(poles), 1e-300)
        return -float(poles.real.max()), float((-poles.real / mags).min())

    def pole_magnitude(self, theta, smallest: bool = False) -> float:
        """Largest (``smallest``: least) closed-loop pole magnitude of ``theta``, rad/s."""
        self._companion[0] = -self.cmap.coefficients(theta)
        mags = np.abs(np.linalg.eigvals(self._companion))
        return float(mags.min() if smallest else mags.max())

    def feasible(self, theta, tol: float = 1e-9) -> bool:
        if np.any(theta <= 0):
            return False
        if self.b0_min is not None and theta[0] < self.b0_min * (1 - tol):
            return False
        if self.b1_max is not None and theta[1] > self.b1_max * (1 + tol):
            return False
        if self.z_min is not None and self.summary(theta)[1] < self.z_min - 1e-6:
            return False
        if self.r_max is not None and self.pole_magnitude(theta) > self.r_max * self.ref * (1 + 1e-6):
            return False
        if self.use_sampling and not self.keeps(theta):
            return False
        if self.r_min is not None and self.pole_magnitude(theta, smallest=True) < \
                self.r_min * self.ref * (1 - 1e-6):
            return False
        if self.use_lag and not self.keeps(theta, self.lag):
            return False
        return not (self.use_effort and self.e_max is not None
                    and self.effort(theta) > self.e_max * (1 + 1e-3))

    def _value(self, theta) -> float:
        """The objective on actual gains; −inf when a bound is violated."""
        self.evaluations += 1
        if not self.feasible(theta):
            return -math.inf
        decay, damping = self.summary(theta)
        return (1 - self.w) * decay / self.ref + self.w * damping

    def polish(self, theta) -> np.ndarray:
        """Bounded Nelder–Mead in log-gains on the true objective (keeps only improvements)."""
        lo = np.full(len(theta), -np.inf)
        hi = np.full(len(theta), np.inf)
        if self.b0_min is not None:
            lo[0] = math.log(self.b0_min)
        if self.b1_max is not None:
            hi[1] = math.log(self.b1_max)
        x0 = np.clip(np.log(np.maximum(theta, 1e-300)), lo, hi)

        def f(x):
            v = self._value(np.exp(np.clip(x, lo, hi)))
            return -v if math.isfinite(v) else 1e6

        budget = (40 if self.use_effort else 150) * len(x0)
        res = minimize(f, x0, method="Nelder-Mead", bounds=list(zip(lo, hi, strict=True)),
                       options={"xatol": 1e-10, "fatol": 1e-12, "maxiter": budget,
                                "adaptive": True})
        better = np.exp(np.clip(res.x, lo, hi))
        return better if f(res.x) < f(x0) else np.exp(x0)

    def binding(self, theta) -> tuple[str, ...]:
        out = []
        if self.b0_min is not None and theta[0] <= self.b0_min * (1 + 1e-4):
            out.append("beta0_min")
        if self.b1_max is not None and theta[1] >= self.b1_max * (1 - 1e-4):
            out.append("beta1_max")
        if self.z_min is not None and self.summary(theta)[1] <= self.z_min + 1e-4:
            out.append("damping_min")
        if self.e_max is not None:
            trial = self.design.with_axes({**self.design.axes, self.axis: self.cmap.loop_of(theta)})
            if peak_effort(trial, self.axis) >= self.e_max * (1 - 1e-2):
                out.append("effort_max")
        if self.use_sampling and self.kept_active(theta):
            out.append("sampled_stability")
        if self.r_max is not None and self.pole_magnitude(theta) >= self.r_max * self.ref * (1 - 1e-4):
            out.append("separation")
        if self.r_min is not None and self.pole_magnitude(theta, smallest=True) <= \
                self.r_min * self.ref * (1 + 1e-4):
            out.append("pole_floor")
        if self.use_lag and self.kept_active(theta, self.lag):
            out.append("motor_lag")
        return tuple(out)
