"""Render :class:`~vdva_design.proofs.design_proofs.DesignProofs` as GitHub-flavoured Markdown with LaTeX.

Output is deterministic (no timestamps, no timings, stable order), so
regenerating ``derivations/`` is byte-identical.
"""

from __future__ import annotations

import re

from vdva_design.design import AXES, Design
from vdva_design.proofs.design_proofs import DesignProofs
from vdva_design.proofs.proof import Proof

__all__ = ["PROOF_FILES", "proof_cells", "render_derivations", "render_proof_section", "verdict_word"]

#: proof key → (file name, heading), in the order of the issue's list.
PROOF_FILES = {
    "feedback-linearisation": ("01-feedback-linearisation.md", "1. Feedback linearisation"),
    "error-polynomial": ("02-error-polynomial.md", "2. Closed-loop error polynomial (Eq. 17)"),
    "hurwitz": ("03-hurwitz.md", "3. Routh–Hurwitz stability"),
    "lyapunov": ("04-lyapunov.md", "4. Lyapunov function and LaSalle's argument (Eqs. 9–12)"),
    "rejection": ("05-rejection.md", "5. Harmonic rejection"),
    "internal-model": ("06-internal-model.md", "6. Internal-model equivalence"),
    "resonant-equivalence": ("07-resonant-equivalence.md",
                             "7. Equivalence to a phase-compensated resonant controller"),
}

_AXIS_NAME = {"x": "x", "y": "y", "z": "z", "phi": "φ (roll)", "theta": "θ (pitch)", "psi": "ψ (yaw)"}


def verdict_word(ok: bool) -> str:
    """``proved`` or ``FAILED``."""
    return "proved" if ok else "**FAILED**"


def _display_math(text: str) -> str:
    """Put every ``$$…$$`` on lines of its own, as GitHub's renderer wants."""
    return re.sub(r"\s*\$\$(.+?)\$\$\s*", lambda m: f"\n\n$$\n{m.group(1).strip()}\n$$\n\n", text,
                  flags=re.S).strip()


def render_proof_section(proof: Proof, level: int = 3) -> str:
    """One proof as Markdown: heading, verdict, statement, numbered derivation steps."""
    where = f" — axis {_AXIS_NAME[proof.axis]}" if proof.axis else ""
    scope = ("for all positive parameters" if proof.scope == "symbolic"
             else "for this design's numbers, exactly")
    lines = [f"{'#' * level} {proof.title}{where}", "",
             f"**Verdict: {verdict_word(proof.verified)}** ({scope})."
             + (f" Reason: {proof.reason}." if proof.reason else ""), "",
             f"**Claim.** {proof.statement}", "", "**Derivation.**", ""]
    for k, step in enumerate(proof.steps, start=1):
        body = _display_math(step).replace("\n", "\n   ")
        lines += ["\n".join(ln.rstrip() for ln in (f"{k}. " + body).split("\n")), ""]
    return "\n".join(lines).rstrip() + "\n"


def proof_cells(proofs: list[Proof], *, mark: str = "") -> list[str]:
    """One verdict per axis in :data:`AXES` order for the proofs of one key.

    A whole-vehicle proof (``axis`` None) fills every cell; ``mark`` is appended to the
    verdict of a proof checked only on the design's numbers (scope ``"design"``).
    """
    if proofs[0].axis is None:
        return [verdict_word(proofs[0].verified)] * len(AXES)
    by_axis = {p.axis: p for p in proofs}
    return [verdict_word(by_axis[a].verified) + (mark if by_axis[a].scope != "symbolic" else "")
            if a in by_axis else "—" for a in AXES]


def _summary_table(result: DesignProofs) -> list[str]:
    header = "| proof | " + " | ".join(_AXIS_NAME[a] for a in AXES) + " |"
    lines = [header, "|---|" + "---|" * len(AXES)]
    for key, (fname, heading) in PROOF_FILES.items():
        proofs = result.by_key(key)
        if not proofs:
            continue
        lines.append(f"| [{heading}]({fname}) | " + " | ".join(proof_cells(proofs)) + " |")
    return lines


def _design_lines(design: Design) -> list[str]:
    v = design.vehicle
    lines = [f"Design **{design.name}** (tuning: {design.tuning}). Vehicle: $m = {v.mass:g}$ kg, "
             f"$J = ({v.inertia[0]:g}, {v.inertia[1]:g}, {v.inertia[2]:g})$ kg·m², "
             f"$J_r\\Omega_n = {v.rotor_inertia * v.rotor_speed:g}$ N·m·s.", "",
             "| axis | β0 | β1 | absorbers (Ω rad/s, m_a) |", "|---|---|---|---|"]
    for a in AXES:
        loop = design.axes[a]
        abs_txt = ", ".join(f"{ab.omega:g} rad/s, {ab.mass:g}" for ab in loop.absorbers) or "none (PD)"
        lines.append(f"| {_AXIS_NAME[a]} | {loop.beta0:g} | {loop.beta1:g} | {abs_txt} |")
    return lines


def render_derivations(result: DesignProofs) -> dict[str, str]:
    """All Markdown files of the derivations: ``README.md`` (index) and one file a proof.

    Returns
    -------
    dict
        File name → text, in writing order.
    """
    design = result.design
    verdict = "every proof holds" if result.verified else (
        f"{len(result.failures())} proof(s) FAILED: "
        + ", ".join(f"{p.key}" + (f" ({p.axis})" if p.axis else "") for p in result.failures()))
    index = ["# Derivations: symbolic proofs of the closed loop", "",
             "Derived by SymPy from the one model of the plant (Eq. 3) and the control law "
             "(Eqs. 13–16) in `vdva_design/model/equations.py`; equation numbers are those of "
             "Beltran-Carbajal et al., *Mathematics* 10(2):235 (2022). "
             "Nothing here is typed in: the paper's formulas appear only as the claims checked.", "",
             f"**Result: {verdict}.**", "", *_design_lines(design), "", *_summary_table(result), "",
             "Notes:", "",
             "- $M$ is $m$ on $x, y, z$ and $J_x, J_y, J_z$ on $\\phi, \\theta, \\psi$; "
             "$e = i - i^*$; $\\Omega_k^2 = k_{a,k}/m_{a,k}$ (Eq. 6).",
             "- Proofs 2–6 are symbolic for all positive parameters (and distinct absorber "
             "frequencies) where stated; each also evaluates the design's own numbers exactly.",
             "- Written by `vdva derive` (and by `vdva build`, which regenerates the repository's "
             "copy with `vdva build --reference --out .`).", ""]
    files = {"README.md": "\n".join(index)}
    for key, (fname, heading) in PROOF_FILES.items():
        proofs = result.by_key(key)
        body = [f"# {heading}", "", "[← all proofs](README.md)", ""]
        for p in proofs:
            body.append(render_proof_section(p, level=2))
        files[fname] = "\n".join(body).rstrip() + "\n"
    return files
