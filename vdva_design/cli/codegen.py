"""``vdva codegen``: write the embedded C controller step for a design.

Exit codes: 0 written; 1 the design fails a check (nothing written; ``--force``
writes it anyway and the header says so); 2 bad input (nothing written).

``--target cortex-m4f`` also writes ``firmware/`` (:mod:`vdva_design.codegen.firmware`):
the bare-metal harness, the mps2-an386 linker script and a Makefile, with the inputs of
the recorded disturbed hover (:func:`vdva_design.sim.pil_recording.record_pil_vectors`; for a
design with moving absorbers 20–30 s of ``paper-1-moving``, the rotor speed ramping from 25 s),
so ``make -C OUT/firmware qemu`` runs the step under QEMU as it is and judges the run against
the host build (PASS or FAIL, with the exit status). The Cortex-M4F forces float reals: when
the design's precision is double, a note says so and gives both design fingerprints.
"""

from __future__ import annotations

import click

from vdva_design.cli._common import config_argument, default_out, fail_on_config_error, load, out_option
from vdva_design.codegen.firmware import FIRMWARE_DIR, require_float, write_firmware
from vdva_design.codegen.generate import DesignRejected, generate, write_code
from vdva_design.fileio import atomic_dir
from vdva_design.sim.pil_recording import PIL_SCENARIO, record_pil_vectors
from vdva_design.tuning.resolve import design_fingerprint

#: What a design with moving absorbers records for the harness: the ramp of issue 13.
_MOVING_RECORDING = "paper-1-moving"

__all__ = ["command"]


@click.command("codegen")
@config_argument
@click.option("--precision", type=click.Choice(["float", "double"]), default=None,
              help="C type of every real (casadi_real). Default: the design's (double).")
@click.option("--rate", type=float, default=None, metavar="HZ",
              help="Controller rate in Hz. Default: the design's (1000).")
@click.option("--prefix", default="vdva", show_default=True,
              help="Prefix of the files and of every exported C symbol.")
@click.option("--rotor-forces/--no-rotor-forces", default=True, show_default=True,
              help="Also output the rotor forces of Eq. 1, clipped to [0, max_rotor_force].")
@out_option("Folder for the C files (the build's codegen/).", default_out("codegen"))
@click.option("--force", is_flag=True, help="Generate even if a design check fails.")
@click.option("--specialise", is_flag=True,
              help="Compile the design's parameters in (no parameter struct: "
                   "<prefix>_step(state, meas, setp, out)); the leanest step, for a fixed vehicle. "
                   "Regenerate to change a parameter.")
@click.option("--target", type=click.Choice(["host", "cortex-m4f"]), default="host", show_default=True,
              help="cortex-m4f: also write firmware/ (bare-metal harness, linker script, Makefile "
                   "targets firmware and qemu for mps2-an386, recorded inputs); precision float.")
@fail_on_config_error
def command(config, precision, rate, prefix, rotor_forces, out, force, target, specialise):
    """Generate the embedded C controller step (CasADi) with its header and build files.

    The design is CONFIG's, tuned by its [tuning] table as every command resolves
    it, and checked first (every axis loop, continuous and sampled at the controller
    rate); a failing design is refused with exit 1 unless --force.
    """
    if target == "cortex-m4f":
        precision = precision or "float"
        require_float(precision)
    resolved = load(config)
    try:
        code = generate(resolved.design, prefix=prefix, precision=precision, rate=rate,
                        rotors=rotor_forces, force=force, specialise=specialise)
    except DesignRejected as exc:
        click.echo("error: refusing to generate code: the design fails its checks:", err=True)
        for line in exc.result.failures:
            click.echo(f"  - {line}", err=True)
        click.echo("(use --force to generate it anyway)", err=True)
        raise SystemExit(1) from None
    # moving absorbers: the recording is the ramp (from 20 s: the disturbances on, the ramp
    # from 25 s), so the emulated step sees its frequency input or its estimators move
    scenario, start = ((_MOVING_RECORDING, 20.0) if code.design.adaptive_absorbers()
                       else (PIL_SCENARIO, 0.0))
    vectors = (record_pil_vectors(code.design, scenario, start=start) if target == "cortex-m4f"
               else None)
    with atomic_dir(out) as stage:
        write_code(code, stage)
        if vectors is not None:
            write_firmware(stage, code, vectors)
    if code.forced:
        click.echo("warning: design fails its checks; generated with --force:", err=True)
        for line in code.check.failures:
            click.echo(f"  - {line}", err=True)
    it = code.interface
    compiled_in = ", parameters compiled in" if it.specialised else ""
    click.echo(f"wrote {len(code.files)} files to {out}: {it.prefix}.h, {it.prefix}.c "
               f"({it.precision}, {code.design.controller.rate:g} Hz{compiled_in}; "
               f"design fingerprint {code.fingerprint})")
    if target == "cortex-m4f" and resolved.design.controller.precision != it.precision:
        click.echo(f"note: --target cortex-m4f generates {it.precision} reals (the design's precision "
                   f"is {resolved.design.controller.precision}: the M4F's FPU is single precision), "
                   f"so the design fingerprint is {code.fingerprint}, not "
                   f"{design_fingerprint(resolved.design)}")
    if vectors is not None:
        click.echo(f"wrote {out}/{FIRMWARE_DIR}/: Cortex-M4F harness with {len(vectors)} recorded steps "
                   f"({vectors.source}); run and judge it (PASS or FAIL) with "
                   f"make -C {out}/{FIRMWARE_DIR} qemu")
