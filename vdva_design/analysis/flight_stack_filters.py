"""The rotor-harmonic notch banks flight stacks ship, on the measurement of vdva's PD loop.

Three banks, as their code computes them (each a cascade of digital biquads at the loop
rate, one per harmonic of the rotor frequency f = Ω/2π, on the *measured* rate):

* **PX4** dynamic notch from ESC RPM (``VehicleAngularVelocity``, ``math::NotchFilter``):
  ``IMU_GYRO_DNF_HMC`` = 3 harmonics, ``IMU_GYRO_DNF_BW`` = 15 Hz each; per harmonic
  h the centre is max(h f, f_min + (h − 1)·BW/2) with f_min = max(``IMU_GYRO_DNF_MIN`` = 25 Hz,
  BW): below the minimum the notch is *parked*, not disabled. ``setParameters``:
  α = tan(π BW/f_s), β = −cos(2π f_c/f_s), b = (1, 2β, 1)/(1 + α), a = (1, 2β/(1 + α),
  (1 − α)/(1 + α)).
* **ArduPilot** harmonic notch (``HarmonicNotchFilter``, ``NotchFilter``): ``INS_HNTCH_HMNCS``
  = 3 (harmonics 1 and 2), bandwidth f/2, ``INS_HNTCH_ATT`` = 40 dB; A and Q once from the
  fundamental (``calculate_A_and_Q``: A = 10^(−att/40), octaves = 2 log2(f/(f − BW/2)),
  Q = √(2^oct)/(2^oct − 1)), each harmonic ``init_with_A_and_Q`` at h f: ω = 2π h f/f_s,
  α = sin ω/(2Q), b = (1 + αA², −2 cos ω, 1 − αA²), a = (1 + α, −2 cos ω, 1 − α);
  depth A² = 10^(−att/20) at each centre.
* **Betaflight** RPM filter (``rpmNotchUpdate``: a trapezoidal state-variable notch, the
  bilinear map of (s² + ω0²)/(s² + (ω0/Q) s + ω0²) prewarped at ω0): ``rpm_filter_harmonics``
  = 3, ``rpm_filter_q`` = 500 (Q = 5), ``rpm_filter_min_hz`` = 100 Hz with a 50 Hz fade
  (``rpm_filter_fade_range_hz``): a harmonic at or below 100 Hz has weight 0, i.e. is off;
  the weight w scales the notch: output = x − w·(1/Q)·band.

"As shipped" applies each stack's minimum-frequency rule at the axis's f; "form at Ω" the
same bank with that rule removed (every centre at h f, full weight): what the filter shape
alone does. On the measurement the bank blinds the loop at its centres, so at Ω the error is
the open plant's, 1/(M Ω²): a measurement filter cannot reject a force there, it can only
stop the controller from reacting to it. The phase each bank adds at vdva's PD crossover ωc
is the cost it charges every loop it sits in. Stability and M_s are of vdva's PD with the bank
on its measurement, the bank mapped to continuous time by the inverse bilinear map at f_s
(the stacks filter the gyro of the attitude loops; on x, y, z no stack applies them, and the
rows there show the filter form only).

Examples
--------
>>> bank = px4_dynamic_notch(100.0, 1000.0)
>>> [round(c, 3) for c in bank.centres_hz], bank.shipped
([100.0, 200.0, 300.0], True)
>>> round(float(abs(bank.response(2 * math.pi * 100.0))), 9)
0.0
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vdva_design.design import Design

__all__ = ["BANKS", "BankResult", "FilterBank", "ardupilot_harmonic_notch", "bank_comparison",
           "bank_table", "betaflight_rpm_filter", "px4_dynamic_notch"]


@dataclass(frozen=True)
class FilterBank:
    """A cascade of digital biquads, b/a normalised to a0 = 1, at ``rate_hz``.

    Attributes
    ----------
    stack : str
        ``px4``, ``ardupilot`` or ``betaflight``.
    centres_hz : tuple of float
        The centre of each active section, Hz.
    sections : tuple
        ((b0, b1, b2), (1, a1, a2)) per section.
    rate_hz : float
        Sample rate, Hz.
    shipped : bool
        True: the stack's minimum-frequency rule applied; False: the form at h f.
    note : str
        What the rule did at this f ('' when nothing).
    """

    stack: str
    centres_hz: tuple[float, ...]
    sections: tuple
    rate_hz: float
    shipped: bool
    note: str = ""

    def response(self, w) -> np.ndarray:
        """N(e^{jωT}) at ω (rad/s): the product of the sections (1 when none is active)."""
        z1 = np.exp(-1j * np.asarray(w, dtype=float) / self.rate_hz)
        out = np.ones_like(z1)
        for b, a in self.sections:
            out = out * np.polyval(b[::-1], z1) / np.polyval(a[::-1], z1)
        return out

    def continuous(self) -> tuple[np.ndarray, np.ndarray]:
        """(num, den) in s of the cascade by the inverse bilinear map z = (1 + sT/2)/(1 − sT/2)."""
        h = 0.5 / self.rate_hz
        p, m = np.array([h, 1.0]), np.array([-h, 1.0])           # 1 + sT/2, 1 − sT/2
        num, den = np.array([1.0]), np.array([1.0])
        for b, a in self.sections:
            basis = [np.polymul(p, p), np.polymul(p, m), np.polymul(m, m)]
            num = np.polymul(num, sum(c * q for c, q in zip(b, basis, strict=True)))
            den = np.polymul(den, sum(c * q for c, q in zip(a, basis, strict=True)))
        return num, den


def px4_dynamic_notch(f_hz: float, rate_hz: float, *, shipped: bool = True, harmonics: int = 3,
                      bandwidth_hz: float = 15.0, min_hz: float = 25.0) -> FilterBank:
    """PX4's ESC-RPM dynamic notch at rotor frequency ``f_hz`` (module notes)."""
    f_min = max(min_hz, bandwidth_hz)
    centres, sections = [], []
    for h in range(1, harmonics + 1):
        fc = max(h * f_hz, f_min + (h - 1) * 0.5 * bandwidth_hz) if shipped else h * f_hz
        if not 0.0 < fc < rate_hz / 2:
            continue
        alpha, beta = math.tan(math.pi * bandwidth_hz / rate_hz), -math.cos(2 * math.pi * fc / rate_hz)
        k = 1.0 / (alpha + 1.0)
        centres.append(fc)
        sections.append(((k, 2 * beta * k, k), (1.0, 2 * beta * k, (1.0 - alpha) * k)))
    parked = shipped and any(c != h * f_hz for h, c in enumerate(centres, start=1))
    note = f"parked at {', '.join(f'{c:.4g}' for c in centres)} Hz (minimum {f_min:g} Hz)" if parked else ""
    return FilterBank("px4", tuple(centres), tuple(sections), rate_hz, shipped, note)


def ardupilot_harmonic_notch(f_hz: float, rate_hz: float, *, shipped: bool = True,
                             harmonics: tuple[int, ...] = (1, 2), attenuation_db: float = 40.0
                             ) -> FilterBank:
    """ArduPilot's harmonic notch at ``f_hz``, bandwidth f/2, 40 dB (module notes)."""
    bw = 0.5 * f_hz
    fc0 = min(max(f_hz, 0.52 * bw), 0.48 * rate_hz)
    A = 10.0 ** (-attenuation_db / 40.0)
    octaves = 2.0 * math.log2(fc0 / (fc0 - bw / 2.0))
    Q = math.sqrt(2.0**octaves) / (2.0**octaves - 1.0)
    centres, sections = [], []
    for h in harmonics:
        fc = h * fc0
        if not 0.0 < fc < rate_hz / 2:
            continue
        w = 2 * math.pi * fc / rate_hz
        alpha = math.sin(w) / (2 * Q)
        a0 = 1.0 + alpha
        centres.append(fc)
        sections.append((((1 + alpha * A * A) / a0, -2 * math.cos(w) / a0, (1 - alpha * A * A) / a0),
                         (1.0, -2 * math.cos(w) / a0, (1 - alpha) / a0)))
    return FilterBank("ardupilot", tuple(centres), tuple(sections), rate_hz, shipped)


def betaflight_rpm_filter(f_hz: float, rate_hz: float, *, shipped: bool = True, harmonics: int = 3,
                          q: float = 5.0, min_hz: float = 100.0, fade_hz: float = 50.0) -> FilterBank:
    """Betaflight's RPM filter at ``f_hz``, Q = 5 (module notes)."""
    centres, sections, off = [], [], []
    for h in range(1, harmonics + 1):
        fc = min(max(h * f_hz, min_hz), 0.48 * rate_hz) if shipped else h * f_hz
        weight = min(1.0, (fc - min_hz) / fade_hz) if shipped else 1.0
        if weight <= 0.0 or not 0.0 < fc < rate_hz / 2:
            off.append(h)
            continue
        g = math.tan(math.pi * fc / rate_hz)
        k = weight / q
        # x − (w/Q)·band of the trapezoidal SVF, band = g(1 − z⁻²)/D(z⁻¹), D below
        den = np.array([1 + g / q + g * g, 2 * (g * g - 1), 1 - g / q + g * g])
        band = np.array([g, 0.0, -g])
        num = den - k * band
        centres.append(fc)
        sections.append((tuple(num / den[0]), tuple(den / den[0])))
    note = f"harmonic {', '.join(map(str, off))} off (at or below {min_hz:g} Hz)" if shipped and off else ""
    return FilterBank("betaflight", tuple(centres), tuple(sections), rate_hz, shipped, note)


#: The banks compared, by stack name.
BANKS = {"px4": px4_dynamic_notch, "ardupilot": ardupilot_harmonic_notch,
         "betaflight": betaflight_rpm_filter}


@dataclass(frozen=True)
class BankResult:
    """One bank on the measurement of vdva's PD loop of one axis.

    Attributes
    ----------
    axis : str
    omega : float
        Ω, rad/s (the rotor frequency f = Ω/2π is the bank's fundamental).
    bank : FilterBank
    depth_db : float
        20 log10 |N(e^{jΩT})|, dB (−∞: an exact zero at Ω).
    phase_lag_deg : float
        −∠N(e^{jωc T}) at vdva's PD crossover ωc, degrees (> 0: a lag).
    crossover : float
        ωc, rad/s.
    attenuation_db : float
        20 log10 |E/F(jΩ)| against vdva's PD alone, dB.
    open_plant_db : float
        20 log10 (|E/F(jΩ)| M Ω²): against the open plant 1/(M Ω²), dB (0: the loop does
        not act at Ω at all, the measurement notch's case).
    stable : bool
        The PD loop with the bank (continuous map, actuator lag) stable.
    sensitivity_peak : float
        M_s with the bank, the lag and the hold's T/2 (nan when unstable).
    """

    axis: str
    omega: float
    bank: FilterBank
    depth_db: float
    phase_lag_deg: float
    crossover: float
    attenuation_db: float
    stable: bool
    sensitivity_peak: float
    open_plant_db: float = math.nan


def bank_comparison(design: Design, axis: str, omega: float, crossover: float) -> list[BankResult]:
    """Every bank of :data:`BANKS`, as shipped and as the form at Ω, on ``axis``'s PD loop at
    ``omega`` (rad/s); ``crossover`` is vdva's PD crossover ωc (rad/s)."""
    loop, M = design.axes[axis], design.vehicle.axis_inertia(axis)
    tau, rate = float(design.vehicle.motor_time_constant), float(design.controller.rate)
    q = np.array([tau, 1.0]) if tau > 0 else np.array([1.0])
    pd = np.array([loop.beta1, loop.beta0])
    f = omega / (2 * math.pi)

    def ef(s, n):
        return np.polyval(q, s) / (M * s * s * np.polyval(q, s) + np.polyval(pd, s) * n)
    s0 = 1j * omega
    out = []
    for make in BANKS.values():
        for shipped in (True, False):
            bank = make(f, rate, shipped=shipped)
            n_omega, n_c = complex(bank.response(omega)), complex(bank.response(crossover))
            num, den = bank.continuous()
            char = np.polyadd(np.polymul(np.polymul([M, 0.0, 0.0], q), den), np.polymul(pd, num))
            stable = bool(np.max(np.roots(char).real) < 0.0)
            s = 1j * np.geomspace(omega * 1e-3, min(omega * 1e3, math.pi * rate), 4001)
            plant = M * s * s * np.polyval(q, s)
            ms = float(np.max(np.abs(plant / (plant + np.polyval(pd, s) * bank.response(s.imag)
                                               * np.exp(-s * 0.5 / rate)))))
            ratio = abs(ef(s0, n_omega) / ef(s0, 1.0))
            out.append(BankResult(
                axis=axis, omega=float(omega), bank=bank,
                depth_db=-math.inf if abs(n_omega) < 1e-10 else 20 * math.log10(abs(n_omega)),
                phase_lag_deg=-math.degrees(np.angle(n_c)), crossover=float(crossover),
                attenuation_db=20 * math.log10(ratio), stable=stable,
                open_plant_db=20 * math.log10(abs(ef(s0, n_omega)) * M * omega * omega),
                sensitivity_peak=ms if stable else math.nan))
    return out


def _n(x: float, digits: int = 4) -> str:
    if math.isnan(x):
        return "–"
    if math.isinf(x):
        return "∞" if x > 0 else "−∞"
    return f"{x:.{digits}g}".replace("-", "−")


def bank_table(results: list[BankResult]) -> list[str]:
    """Markdown: one row per bank and variant (one table for every axis given)."""
    lines = ["| axis | Ω (rad/s) | stack | variant | centres (Hz) | depth at Ω (dB) | "
             "phase lag at ωc (°; < 0: a lead) | ωc (rad/s) | \\|E/F(jΩ)\\| vs PD (dB) | "
             "\\|E/F(jΩ)\\| vs open plant (dB) | PD + bank stable | M_s |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        variant = "as shipped" if r.bank.shipped else "form at Ω"
        if r.bank.note:
            variant += f" ({r.bank.note})"
        centres = ", ".join(_n(c) for c in r.bank.centres_hz) or "none"
        lines.append(f"| {r.axis} | {_n(r.omega)} | {r.bank.stack} | {variant} | {centres} | "
                     f"{_n(r.depth_db, 3)} | {_n(r.phase_lag_deg, 3)} | {_n(r.crossover)} | "
                     f"{_n(r.attenuation_db, 3)} | {_n(r.open_plant_db, 3)} | "
                     f"{'yes' if r.stable else 'no'} | "
                     f"{_n(r.sensitivity_peak, 3)} |")
    return lines
