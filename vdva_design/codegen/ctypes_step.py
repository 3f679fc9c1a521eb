"""Build the generated C with ``make`` and call its step from Python (ctypes).

For tests, the simulator's C-in-the-loop mode (:mod:`vdva_design.sim.c_in_the_loop`) and notebooks: the same
``<prefix>_step`` a flight controller links, on NumPy arrays. Every struct of the
generated header is an array of ``<prefix>_real`` in member order (the generated
source checks it at compile time), so NumPy buffers are passed as the structs.

Examples
--------
At the setpoint the paper's controller holds the hover: thrust m·g (0.98 kg · 9.81 m/s²,
in N), no torque, a quarter of the thrust on each rotor, status 0 (this needs ``make`` and
a C compiler).

>>> import shutil, tempfile, numpy as np
>>> from vdva_design.codegen.generate import generate, write_code
>>> from vdva_design.design import paper_design
>>> if not (shutil.which("make") and shutil.which("cc")):
...     import pytest; pytest.skip("needs make and a C compiler")
>>> code = generate(paper_design(), check=False)
>>> with tempfile.TemporaryDirectory() as tmp:
...     files = write_code(code, tmp)
...     step = CompiledStep(build_shared(tmp), code.interface)
...     out, xi_next, status, forces = step(np.zeros(12), np.zeros(12), np.zeros(16))
>>> (out + 0.0).round(9).tolist(), status
([9.6138, 0.0, 0.0, 0.0], 0)
>>> forces.round(9).tolist()
[2.40345, 2.40345, 2.40345, 2.40345]
"""

from __future__ import annotations

import ctypes
import os
import subprocess
from pathlib import Path

import numpy as np

__all__ = ["STRICT_CFLAGS", "CompiledStep", "build_shared", "compile_shared", "make"]

STRICT_CFLAGS = "-std=c99 -pedantic -Wall -Wextra -Werror"


def make(folder: str | os.PathLike, *targets: str, build: str | os.PathLike | None = None,
         cc: str | None = None, cflags: str | None = None, **variables: str) -> subprocess.CompletedProcess:
    """Run ``make -C folder targets`` with ``CC``, ``CFLAGS``, ``BUILD`` and other variables.

    Raises
    ------
    subprocess.CalledProcessError
        The build failed (compiler output in ``stderr``/``stdout``).
    """
    args = ["make", "-s", "-C", str(folder), *targets]
    if build is not None:
        args.append(f"BUILD={Path(build).resolve()}")
    if cc is not None:
        args.append(f"CC={cc}")
    if cflags is not None:
        args.append(f"CFLAGS={cflags}")
    args += [f"{k}={v}" for k, v in variables.items()]
    return subprocess.run(args, check=True, capture_output=True, text=True)


def build_shared(folder: str | os.PathLike, build: str | os.PathLike | None = None, *,
                 cc: str | None = None, cflags: str = f"{STRICT_CFLAGS} -O2") -> Path:
    """Build ``lib<prefix>.so`` of a generated folder (``make shared``); return its path."""
    folder = Path(folder)
    build = Path(build) if build is not None else folder / "build"
    make(folder, "shared", build=build, cc=cc, cflags=cflags)
    libs = sorted(build.glob("lib*.so"))
    if len(libs) != 1:
        raise FileNotFoundError(f"expected one shared library in {build}, found {libs}")
    return libs[0]


def compile_shared(folder: str | os.PathLike, out: str | os.PathLike, compiler: str, *,
                   prefix: str = "vdva", cflags: str = f"{STRICT_CFLAGS} -O2") -> Path:
    """Compile ``<prefix>.c`` of a generated folder into the shared library ``out``, without make.

    The recipe of the generated Makefile's ``shared`` target: ``compiler CFLAGS -fPIC
    -shared <prefix>.c -lm -o out``.

    Raises
    ------
    RuntimeError
        The compiler failed (its output in the message).
    """
    folder = Path(folder)
    proc = subprocess.run([compiler, *cflags.split(), "-fPIC", "-shared", f"-I{folder}",
                           str(folder / f"{prefix}.c"), "-lm", "-o", str(out)],
                          capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"compiling the generated step with {compiler} failed:\n{proc.stderr}")
    return Path(out)


class CompiledStep:
    """The generated ``<prefix>_step`` loaded with ctypes.

    Parameters
    ----------
    library : path
        A shared library built from the generated folder (:func:`build_shared`).
    iface : CInterface
        :func:`vdva_design.codegen.generate.interface` of the same generation.
    symbol : str, optional
        Another function with the step's signature to call (default ``<prefix>_step``),
        e.g. a hand-written step linked into the same library.

    Calling it, ``step(y, r, xi, p=None, rotor_speed=None)`` → ``(out, xi_next, status,
    forces)`` (``rotor_speed``, rad/s, required by a step with moving absorbers): NumPy
    float64 arrays (out of 4, the wrench; forces of 4 or 0) and the status word.
    ``p=None`` uses the design's parameters from ``<prefix>_init``. A specialised step
    (``iface.specialised``) has them compiled in: :attr:`default_params` are then the
    generation's (``iface`` does not hold them: None), and ``p`` must be None.
    :meth:`measurement_from_quaternion` calls the generated attitude conversion.
    """

    def __init__(self, library: str | os.PathLike, iface, symbol: str | None = None):
        self.iface = iface
        self.library = Path(library)
        self._lib = ctypes.CDLL(str(self.library))
        self.dtype = np.float32 if iface.precision == "float" else np.float64
        ptr = ctypes.c_void_p
        specialised = iface.specialised
        self._step = getattr(self._lib, symbol or f"{iface.prefix}_step")
        self.rotor_speed = iface.rotor_speed
        args = [ptr] * (4 if specialised else 5)
        if self.rotor_speed:      # the real rotor_speed, before the output
            args.insert(-1, ctypes.c_float if iface.precision == "float" else ctypes.c_double)
        self._step.argtypes = args
        self._step.restype = ctypes.c_uint32
        self._y = np.zeros(12, self.dtype)
        self._r = np.zeros(12, self.dtype)
        self._xi = np.zeros(iface.n_state_storage, self.dtype)
        self._out = np.zeros(iface.n_output, self.dtype)
        self.default_params = None
        self._p = None
        arrays = (self._xi, self._y, self._r, self._out)
        if not specialised:
            init = getattr(self._lib, f"{iface.prefix}_init")
            init.argtypes = [ptr, ptr]
            init.restype = None
            self.default_params = np.zeros(len(iface.parameter_names), self.dtype)
            init(self.default_params.ctypes.data, None)
            self._p = self.default_params.copy()
            arrays = (self._p, *arrays)
        self._ptrs = tuple(a.ctypes.data for a in arrays)

    def __call__(self, y, r, xi, p=None, rotor_speed=None):
        nxi = len(self.iface.state_names)
        self._y[:] = y
        self._r[:] = r
        if nxi:
            self._xi[:] = xi
        if self._p is not None:
            self._p[:] = self.default_params if p is None else p
        elif p is not None:
            raise ValueError("this step is specialised: its parameters are compiled in (p must be None)")
        if self.rotor_speed:
            if rotor_speed is None:
                raise ValueError("this step takes the rotor speed (rad/s): pass rotor_speed=")
            w = float(self.dtype(rotor_speed))
            status = self._step(*self._ptrs[:-1], w, self._ptrs[-1])
        else:
            status = self._step(*self._ptrs)
        out = self._out.astype(np.float64)
        return out[:4], self._xi[:nxi].astype(np.float64), int(status), out[4:]

    def measurement_from_quaternion(self, q, omega_body) -> np.ndarray:
        """``<prefix>_measurement_from_quaternion``: (φ, θ, ψ, φ̇, θ̇, ψ̇), rad and rad/s (float64).

        ``q``: body-to-world quaternion (w, x, y, z); ``omega_body``: body rates, rad/s.
        Both are rounded to the C real type first.
        """
        if not hasattr(self, "_convert"):
            ptr = ctypes.c_void_p
            self._convert = getattr(self._lib, f"{self.iface.prefix}_measurement_from_quaternion")
            self._convert.argtypes = [ptr, ptr, ptr]
            self._convert.restype = None
        qa = np.ascontiguousarray(q, dtype=self.dtype)
        wa = np.ascontiguousarray(omega_body, dtype=self.dtype)
        if qa.shape != (4,) or wa.shape != (3,):
            raise ValueError(f"needs q of 4 and omega_body of 3 values, got {qa.shape}, {wa.shape}")
        out = np.zeros(6, self.dtype)
        self._convert(qa.ctypes.data, wa.ctypes.data, out.ctypes.data)
        return out.astype(np.float64)

    def run_batch(self, Y, R, XI, P=None, W=None):
        """Step every row of ``Y`` (n, 12), ``R`` (n, 12), ``XI`` (n, n_ξ) (and rotor speeds
        ``W`` (n,), rad/s, for a step with moving absorbers) independently.

        Returns (out (n, 4), xi_next (n, n_ξ), status (n,), forces (n, 4 or 0)).
        """
        n = len(Y)
        nxi = len(self.iface.state_names)
        out = np.zeros((n, 4))
        xi_next = np.zeros((n, nxi))
        forces = np.zeros((n, self.iface.n_output - 4))
        status = np.zeros(n, dtype=np.int64)
        for k in range(n):
            o, x, s, f = self(Y[k], R[k], XI[k] if nxi else None, None if P is None else P[k],
                              None if W is None else W[k])
            out[k], xi_next[k], status[k], forces[k] = o, x, s, f
        return out, xi_next, status, forces
