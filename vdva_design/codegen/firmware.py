"""Processor-in-the-loop (PIL): the generated float step on an emulated Cortex-M4F.

:func:`write_firmware` writes a ``firmware/`` subfolder into a generated C folder (the
files of :func:`vdva_design.codegen.generate.write_code`, float precision): the
bare-metal harness, the linker script of QEMU's ``mps2-an386``, the host program that judges
a run (``check.c``, :mod:`vdva_design.codegen.pil_check`: :func:`compare_outputs` in C) and a
Makefile with the targets ``firmware``, ``qemu`` (run, then judge: PASS or FAIL and its exit
code) and ``compare`` (:mod:`vdva_design.codegen.firmware_files`), plus ``inputs.bin``.
:func:`run_pil` builds the image with ``make`` and runs it under ``qemu-system-arm -icount
shift=0``; :func:`host_outputs` runs the same vectors through the host build of the same
folder (:mod:`vdva_design.codegen.ctypes_step`);
:func:`compare_outputs` states the agreement. The recorded vectors of a closed-loop
flight are :func:`vdva_design.sim.pil_recording.record_pil_vectors` (the simulator is a
later stage than the code generator).

A design with moving absorbers (``source = "rotor"``): its step takes the rotor speed
before the output, so each record carries it (:attr:`PilVectors.rotor_speed`, rad/s, the
speed the sampled loop fed its step), the harness passes it, and the host replay too.

Why a binary file read through semihosting rather than a C header of arrays: the image
does not depend on the vectors (one build serves any recording, no 240,000-literal
header to compile), the float32 values reach the target bit for bit, and the host
writes and reads the files with NumPy. The price, a debugger's semihosting at run time,
is what QEMU provides.

Instructions per step: with ``-icount shift=0`` QEMU's virtual clock advances 1 ns per
executed instruction, so the CMSDK APB timer 0 of mps2-an386 (25 MHz) ticks every 40
instructions, deterministically. (QEMU 7.2's semihosting SYS_ELAPSED reads the host's
clock, and SYS_CLOCK counts centiseconds, so neither is used.) The harness calibrates
the tick against a loop of exactly known instructions and subtracts the loop over the
same records with an empty function of the step's signature: the figure is what one
``<prefix>_step`` call costs beyond an empty call (its ``movs``/``bx`` pair), about
±0.005 instructions over 10⁴ steps.

Examples
--------
>>> v = PilVectors(measurement=np.zeros((2, 12)), setpoint=np.zeros((2, 12)))
>>> len(encode_inputs(v))          # 2 records of 24 float32
192
"""

from __future__ import annotations

import os
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vdva_design.codegen.ctypes_step import CompiledStep, build_shared, make
from vdva_design.codegen.firmware_files import (
    EXIT_CODES,
    QEMU_ARGS,
    firmware_gitignore,
    firmware_makefile,
    harness_source,
    linker_script,
    reads_rotor_speed,
    record_reals,
)
from vdva_design.codegen.pil_check import check_source
from vdva_design.codegen.pil_io import check_rotor_speed, decode_outputs, encode_records
from vdva_design.design import ConfigError
from vdva_design.model.layout import embedded_layout

__all__ = [
    "FIRMWARE_DIR", "INPUT_FILE", "OUTPUT_FILE", "PIL_RTOL", "PilComparison", "PilError",
    "PilResult", "PilVectors", "compare_outputs", "encode_inputs", "firmware_files", "host_outputs",
    "output_full_scale", "qemu_command", "require_float", "run_pil", "write_firmware",
]

#: Subfolder of the generated C folder that holds the firmware.
FIRMWARE_DIR = "firmware"
#: Semihosting input (N records of 24 float32) and output files, in ``firmware/``.
INPUT_FILE = "inputs.bin"
OUTPUT_FILE = "outputs.bin"
#: The agreement asked of the emulated target and the host build (float, both IEEE binary32,
#: differing in libm's last bits): |a − b| ≤ PIL_RTOL · max(|b|, scale), see :func:`compare_outputs`.
PIL_RTOL = 1e-5


class PilError(RuntimeError):
    """The firmware did not build, QEMU failed or timed out, or its output file is malformed."""


@dataclass(frozen=True)
class PilVectors:
    """Measurement/setpoint pairs fed to the step in order, one row per controller period.

    Attributes
    ----------
    measurement : ndarray (n, 12)
        ``<prefix>_measurement`` order: x, y, z (m), φ, θ, ψ (rad), their rates (m/s, rad/s).
    setpoint : ndarray (n, 12)
        ``<prefix>_setpoint`` order: x*, ẋ*, ẍ*, y*, …, ψ̈* (m, m/s, m/s², rad, rad/s, rad/s²).
    t : ndarray (n,)
        Time of each row, s (informative).
    wrench : ndarray (n, 4) or None
        (u, τ_φ, τ_θ, τ_ψ) the recording's own controller applied (N, N·m), when recorded.
    source : str
        Where the vectors come from (scenario, mode, design fingerprint).
    rotor_speed : ndarray (n,) or None
        The ``rotor_speed`` argument of a step with moving absorbers (rad/s); None for a
        step without it.
    """

    measurement: np.ndarray
    setpoint: np.ndarray
    t: np.ndarray | None = None
    wrench: np.ndarray | None = None
    source: str = ""
    rotor_speed: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.measurement)


@dataclass(frozen=True)
class PilResult:
    """One QEMU run of the firmware.

    Attributes
    ----------
    outputs : ndarray (n, n_output)
        ``<prefix>_output`` of every step (u in N, τ in N·m, rotor forces in N), as float64.
    status : ndarray (n,) of int64
        The status word of every step.
    states : ndarray (n, n_state)
        ``<prefix>_state`` after every step (the reals of the struct), as float64.
    steps : int
        Steps the harness ran (its loop counter), to check against the records fed.
    instructions_per_step : float
        Emulated instructions of one step call beyond an empty call, calibrated (see the module).
    ticks_step, ticks_empty : int
        CMSDK timer 0 ticks of the step loop and of the empty loop.
    instructions_per_tick : float
        The calibration: 40.0 under ``-icount shift=0`` at the timer's 25 MHz.
    command : tuple of str
        The QEMU command run (in ``firmware/``).
    console : str
        What the firmware printed through semihosting."""

    outputs: np.ndarray
    status: np.ndarray
    states: np.ndarray
    steps: int
    instructions_per_step: float
    ticks_step: int
    ticks_empty: int
    instructions_per_tick: float
    command: tuple[str, ...]
    console: str = ""


@dataclass(frozen=True)
class PilComparison:
    """Agreement of the emulated outputs with the host build's (see :func:`compare_outputs`).

    Attributes
    ----------
    max_rel_error : float
        max |a − b| / max(|b|, s) over every output of every step, -.
    state_rel_error : float
        The same over every state entry after every step, -.
    status_mismatches : int
        Steps whose status words differ.
    rtol : float
    passed : bool
        Both errors ``<= rtol`` and no status mismatch."""

    max_rel_error: float
    state_rel_error: float
    status_mismatches: int
    rtol: float
    passed: bool


def require_float(precision: str) -> None:
    """Raise ``ConfigError("--precision", …)`` unless ``precision`` is ``"float"``."""
    if precision != "float":
        raise ConfigError("--precision", f"the Cortex-M4F target needs 'float', got {precision!r}: "
                          "its FPU (FPv4-SP) is single precision, so double would run in software "
                          "floating point")


def encode_inputs(vectors: PilVectors) -> bytes:
    """``inputs.bin`` of ``vectors`` (:func:`~vdva_design.codegen.pil_io.encode_records`)."""
    return encode_records(vectors.measurement, vectors.setpoint, vectors.rotor_speed)


def firmware_files(code) -> dict:
    """File name → text of ``firmware/`` for ``code`` (a float :class:`GeneratedCode`)."""
    it = code.interface
    require_float(it.precision)
    p = it.prefix
    return {"main.c": harness_source(p, it.specialised, it.rotor_speed), "link.ld": linker_script(),
            "check.c": check_source(p, output_full_scale(code.design)[:it.n_output], it.specialised,
                                    it.rotor_speed, PIL_RTOL),
            "Makefile": firmware_makefile(p), ".gitignore": firmware_gitignore()}


def write_firmware(folder: str | os.PathLike, code, vectors: PilVectors | None = None) -> list[Path]:
    """Write ``folder/firmware/`` for the generated C in ``folder``; return the paths written.

    Parameters
    ----------
    folder : path
        A folder holding the files of ``code`` (``write_code(code, folder)``).
    code : GeneratedCode
        Float precision (:func:`require_float`).
    vectors : PilVectors, optional
        Written as ``inputs.bin`` (so ``make -C folder/firmware qemu`` runs as is); with
        their rotor speeds exactly when the step takes one.

    Raises
    ------
    ConfigError
        ``code`` is not float (field ``--precision``).
    ValueError
        ``vectors`` carry a rotor speed the step does not take, or lack one it does.
    """
    out = Path(folder) / FIRMWARE_DIR
    files = firmware_files(code)
    if vectors is not None:
        check_rotor_speed(code.interface.rotor_speed, vectors.rotor_speed)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name in sorted(files):
        (out / name).write_text(files[name], encoding="utf-8", newline="\n")
        paths.append(out / name)
    if vectors is not None:
        (out / INPUT_FILE).write_bytes(encode_inputs(vectors))
        paths.append(out / INPUT_FILE)
    return paths


def qemu_command(elf: str | os.PathLike, qemu: str = "qemu-system-arm") -> list[str]:
    """The QEMU command that runs ``elf`` (the ``qemu`` target of the firmware Makefile)."""
    return [qemu, *QEMU_ARGS, "-kernel", str(elf)]


def _tool_output(exc: subprocess.CalledProcessError) -> str:
    return ((exc.stdout or "") + (exc.stderr or "")).strip()


def run_pil(folder: str | os.PathLike, vectors: PilVectors | None = None, *, timeout: float = 300.0,
            cc: str = "arm-none-eabi-gcc", qemu: str = "qemu-system-arm",
            cflags: str | None = None) -> PilResult:
    """Build the firmware of ``folder`` (``make firmware``) and run it under QEMU.

    Parameters
    ----------
    folder : path
        The generated C folder holding ``firmware/`` (:func:`write_firmware`).
    vectors : PilVectors, optional
        Written to ``inputs.bin`` first (a rotor speed exactly when the step takes one, else
        ValueError); default: the ``inputs.bin`` already there.
    timeout : float
        Seconds of QEMU's run before it is killed.
    cc, qemu : str
        The cross compiler and the emulator.
    cflags : str, optional
        Overrides the Makefile's ``CFLAGS`` (default strict C99, ``-O2``).

    Returns
    -------
    PilResult

    Raises
    ------
    PilError
        A tool is missing, the build failed, QEMU failed, timed out or exited non-zero
        (:data:`~vdva_design.codegen.firmware_files.EXIT_CODES`), or ``outputs.bin`` is malformed.
    """
    fw = Path(folder) / FIRMWARE_DIR
    for tool in (cc, qemu, "make"):
        if shutil.which(tool) is None:
            raise PilError(f"{tool} not found on PATH (needed to build and emulate the firmware)")
    rotor_speed = reads_rotor_speed((fw / "main.c").read_text(encoding="utf-8"))
    if vectors is not None:
        check_rotor_speed(rotor_speed, vectors.rotor_speed)
        (fw / INPUT_FILE).write_bytes(encode_inputs(vectors))
    if not (fw / INPUT_FILE).is_file():
        raise PilError(f"{fw / INPUT_FILE} is missing: pass vectors or write them with write_firmware")
    try:
        make(fw, "firmware", cc=cc, cflags=cflags)
    except subprocess.CalledProcessError as exc:
        raise PilError(f"building the firmware in {fw} failed:\n{_tool_output(exc)}") from None
    elves = sorted((fw / "build").glob("*_firmware.elf"))
    if len(elves) != 1:
        raise PilError(f"expected one firmware image in {fw / 'build'}, found {elves}")
    command = qemu_command(elves[0].relative_to(fw), qemu)
    (fw / OUTPUT_FILE).unlink(missing_ok=True)
    try:
        proc = subprocess.run(command, cwd=fw, stdin=subprocess.DEVNULL, capture_output=True,
                              text=True, timeout=timeout, check=False)
    except subprocess.TimeoutExpired:
        raise PilError(f"QEMU did not finish within {timeout:g} s: {' '.join(command)}") from None
    console = proc.stdout + proc.stderr
    if proc.returncode != 0:
        why = EXIT_CODES.get(proc.returncode, "QEMU failed")
        raise PilError(f"the firmware exited with {proc.returncode} ({why}): {' '.join(command)}\n"
                       f"{console.strip()}")
    n_records = (fw / INPUT_FILE).stat().st_size // (4 * record_reals(rotor_speed))
    return _read_outputs(fw / OUTPUT_FILE, n_records, tuple(command), console)


def _read_outputs(path: Path, n_expected: int, command: tuple, console: str) -> PilResult:
    if not path.is_file():
        raise PilError(f"the firmware wrote no {path.name}\n{console.strip()}")
    try:
        head, outputs, status, states = decode_outputs(path.read_bytes())
    except ValueError as exc:
        raise PilError(f"{path}: {exc}") from None
    n = head["n_records"]
    if n != n_expected:
        raise PilError(f"{path}: the firmware read {n} records, {n_expected} were written")
    per_tick = head["calib_instructions"] / head["calib_ticks"]
    ips = (head["ticks_step"] - head["ticks_empty"]) * per_tick / max(n, 1)
    return PilResult(outputs=outputs, status=status, states=states, steps=head["n_done"],
                     instructions_per_step=ips,
                     ticks_step=head["ticks_step"], ticks_empty=head["ticks_empty"],
                     instructions_per_tick=per_tick, command=command, console=console)


def host_outputs(folder: str | os.PathLike, iface, vectors: PilVectors, *,
                 states: np.ndarray | None = None, build: str | os.PathLike | None = None):
    """The same vectors through the host build of the same folder (``make shared``, ctypes).

    Without ``states``, as the firmware runs: ``<prefix>_init`` once, then ``<prefix>_step``
    on every row in order, the state carried. With ``states`` (the emulated run's
    :attr:`PilResult.states`), step k starts from the emulated state after step k − 1 (rest
    for k = 0): each step is compared alone, however the two runs' states have drifted.
    The inputs (with the rotor speed of a step that takes it) are rounded to float32 as
    ``inputs.bin`` holds them.

    Returns
    -------
    outputs : ndarray (n, n_output)
        Wrench (N, N·m) then rotor forces (N), float64.
    status : ndarray (n,) of int64
    states : ndarray (n, n_state)
        The state after every step.
    """
    check_rotor_speed(iface.rotor_speed, vectors.rotor_speed)
    step = CompiledStep(build_shared(folder, build), iface)
    n, nxi = len(vectors), len(iface.state_names)
    y = np.asarray(vectors.measurement).astype(np.float32)
    r = np.asarray(vectors.setpoint).astype(np.float32)
    w = np.full(n, None) if vectors.rotor_speed is None else np.asarray(vectors.rotor_speed, np.float32)
    xi = np.zeros(nxi)
    outputs = np.zeros((n, iface.n_output))
    status = np.zeros(n, np.int64)
    after = np.zeros((n, iface.n_state_storage))
    for k in range(n):
        if states is not None:
            xi = states[k - 1, :nxi] if k else np.zeros(nxi)
        out, xi, status[k], forces = step(y[k], r[k], xi, rotor_speed=w[k])
        outputs[k] = np.concatenate([out, forces])
        after[k, :nxi] = xi
    return outputs, status, after


def output_full_scale(design) -> np.ndarray:
    """Full scale of each ``<prefix>_output`` entry: its saturation limit.

    max_thrust (N) for u, max_torque_φ/θ/ψ (N·m) for τ, and for each rotor force
    max_rotor_force, or max_thrust where that is unlimited (N).
    """
    p = embedded_layout(design).numbers(design)
    rotor = p["max_rotor_force"] if np.isfinite(p["max_rotor_force"]) else p["max_thrust"]
    return np.array([p["max_thrust"], p["max_torque_phi"], p["max_torque_theta"],
                     p["max_torque_psi"], *[rotor] * 4])


def _rel_error(a: np.ndarray, b: np.ndarray, scale: np.ndarray | None) -> float:
    scale = np.maximum(np.abs(b), np.abs(b).max(axis=0) if scale is None else scale)
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.where(a == b, 0.0, np.abs(a - b) / scale)
    return float(rel.max()) if rel.size else 0.0


def compare_outputs(pil: PilResult, host: tuple, scale: np.ndarray | None = None, *,
                    rtol: float = PIL_RTOL) -> PilComparison:
    """How far the emulated outputs and states are from the host build's (:func:`host_outputs`).

    Each output j of step k must satisfy |a_kj − b_kj| ≤ rtol · max(|b_kj|, s_j), a the
    emulated value, b the host's, s_j the output's full scale (``scale``, e.g.
    :func:`output_full_scale`: its saturation limit; default its peak over the run). Full
    scale, because both builds are IEEE binary32 and differ only in the last bits of two
    libm's (newlib's and the host's sinf, cosf, atanf), which the step amplifies where it
    is ill-conditioned in single precision: a few ulps of θ* through the command filter's
    ω² (22,500 s⁻² in the paper's design) and β0_θ = 2,500 move τ_θ by about 1e-5 N·m. That is
    1e-4 of a 0.065 N·m peak but 2e-6 of the 5 N·m the actuator can give; against its value
    at a zero crossing it would be any fraction at all. The states are compared each against
    its own peak (they have no saturation).
    """
    a, sa = np.asarray(pil.outputs, float), np.asarray(pil.states, float)
    b, bs, bx = (np.asarray(x) for x in host)
    if a.shape != b.shape or bs.shape != pil.status.shape or sa.shape != bx.shape:
        raise ValueError(f"shapes differ: emulated {a.shape}, {sa.shape}; host {b.shape}, {bx.shape}")
    err = _rel_error(a, b, scale)
    state_err = _rel_error(sa, bx, None)
    mismatches = int(np.count_nonzero(pil.status != bs))
    return PilComparison(max_rel_error=err, state_rel_error=state_err, status_mismatches=mismatches,
                         rtol=rtol, passed=bool(max(err, state_err) <= rtol and mismatches == 0))
