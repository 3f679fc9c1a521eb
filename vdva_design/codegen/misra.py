"""MISRA C:2012 check of the generated C with cppcheck's MISRA addon, and its deviation list.

:func:`misra_findings` runs ``cppcheck --addon=misra`` on a generated ``<prefix>.c`` (its
header beside it) and returns each finding as (rule, line). The addon is run by rule number
only: the rule texts are MISRA's and not redistributable, so nothing here quotes them.

:data:`DEVIATIONS` is the documented deviation list: every rule the addon reports on the
generated C of any build (double or float, with or without ``--specialise``, rotor forces or
not), with its MISRA category and the reason the generated code departs from it. Each
cppcheck release reports a subset of it (2.10, Debian 12, reports 2.3, 2.5 and 8.7, which
2.17, Debian 13, does not; 2.17 adds 15.5, 18.4 and 21.1): the list covers both, so the check
passes on either and fails on a new departure. A finding of a rule not in it is a new
departure: the tests and CI fail on it (:func:`undocumented`). The generated folder's README
lists the same rules (:func:`deviation_table`).

The required rules deviated from fall in three groups: CasADi's generated expressions
(10.3: a comparison's value stored in a real, 11.9: its NULL tests ``res[i]!=0``, 21.1: its
``_CASADI_NAMESPACE_CONCAT`` macro); the
real-array view of the interface structs (the step passes its structs to CasADi as arrays
of reals, which the header guarantees with compile-time size checks); and the guard code's
compact style (14.4, 15.6, 17.7, 10.4, 12.2, 5.5), kept because the instruction-count and
code-size figures are measured on it.

Examples
--------
>>> sorted(r for r, (cat, _) in DEVIATIONS.items() if cat == "Required")[:3]
['10.3', '10.4', '11.9']
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

__all__ = ["DEVIATIONS", "MISRA_COMMAND", "deviation_table", "misra_findings", "undocumented"]

#: The cppcheck command before the file: C99, the MISRA C:2012 addon, quiet.
MISRA_COMMAND = ("cppcheck", "--addon=misra", "--std=c99", "--quiet", "--error-exitcode=0")

#: Rule number → (MISRA category, why the generated C deviates from it).
DEVIATIONS = {
    "2.3": ("Advisory", "the typedefs vdva_check_* are compile-time size checks of the interface "
                        "structs (a negative array size fails the build); they are never used"),
    "2.5": ("Advisory", "CasADi's naming macros (CASADI_PREFIX and its helpers' names) are "
                        "defined for every generated file, used or not"),
    "5.5": ("Required", "the finiteness sums <prefix>_finite12/16/56 are macros over one loop at "
                        "-Os and unrolled functions otherwise (one definition is compiled)"),
    "8.7": ("Advisory", "<prefix>_measurement_* are API functions for the caller's translation "
                        "units; none is called inside <prefix>.c"),
    "10.3": ("Required", "CasADi stores the value of a comparison (0 or 1) in a real "
                         "(casadi_real a=(x<y)) and the status flags in a real; the guard code "
                         "assigns integer constants (0) to reals and keeps its conditions in int"),
    "10.4": ("Required", "the rotor-clip flag, a real, is compared with the integer 0"),
    "11.5": ("Advisory", "each interface struct is passed to CasADi's function as the array of "
                         "reals it is (the header's size checks guarantee the layout), through "
                         "a cast via void *"),
    "11.9": ("Required", "CasADi tests its output pointers with res[i]!=0 in the functions that "
                         "may be called with NULL outputs (the quaternion conversion)"),
    "12.1": ("Advisory", "the guard conditions and CasADi's fmin/fmax rely on C precedence of "
                         "comparison over && and ?:"),
    "12.2": ("Required", "the status bits are (1u << n) for n up to 15: 1u is of essentially "
                         "unsigned char type for the rule, but an unsigned int in C (at least "
                         "16 bits), so every shift is defined"),
    "12.3": ("Advisory", "CasADi declares its temporaries several to a line"),
    "14.4": ("Required", "the NULL tests of <prefix>_init use the pointer as the condition"),
    "15.5": ("Advisory", "the step returns at once, with the NULL-argument status bit, when a pointer "
                         "argument is NULL (reported by cppcheck 2.17, Debian 13)"),
    "15.6": ("Required", "single-statement if and for bodies of the guard code are written "
                         "without braces"),
    "17.7": ("Required", "CasADi's functions return 0 always; the step ignores it"),
    "18.4": ("Advisory", "the mixer's three parameters are passed to CasADi as the last members of "
                         "the parameter struct, its real-array view offset by a constant (reported "
                         "by cppcheck 2.17, Debian 13)"),
    "20.10": ("Advisory", "CasADi's CASADI_PREFIX macro pastes its prefix with ##"),
    "21.1": ("Required", "CasADi defines its helper macro _CASADI_NAMESPACE_CONCAT, an identifier "
                         "reserved to the implementation (reported by cppcheck 2.17, Debian 13)"),
}

_FINDING_RE = re.compile(r"^(?P<file>[^:\n]+):(?P<line>\d+):\d+: \w+: .*\[misra-c2012-(?P<rule>[\d.]+)\]$",
                         re.M)


def misra_findings(c_file: str | os.PathLike, cppcheck: str = "cppcheck") -> list[tuple[str, int]]:
    """(rule, line) of every MISRA C:2012 finding of cppcheck's addon in ``c_file``.

    Raises
    ------
    FileNotFoundError
        cppcheck is not on PATH.
    subprocess.CalledProcessError
        cppcheck failed.
    """
    if shutil.which(cppcheck) is None:
        raise FileNotFoundError(f"{cppcheck} not found on PATH (Debian package cppcheck)")
    path = Path(c_file).resolve()
    proc = subprocess.run([cppcheck, *MISRA_COMMAND[1:], f"-I{path.parent}", str(path)],
                          capture_output=True, text=True, check=True)
    return [(m["rule"], int(m["line"])) for m in _FINDING_RE.finditer(proc.stderr)]


def undocumented(findings) -> list[tuple[str, int]]:
    """The findings whose rule is not in :data:`DEVIATIONS`."""
    return [f for f in findings if f[0] not in DEVIATIONS]


def deviation_table(prefix: str = "vdva") -> str:
    """The Markdown table of :data:`DEVIATIONS` (rule, category, reason; rules in order), the
    C prefix ``prefix`` in the names."""
    rows = sorted(DEVIATIONS.items(), key=lambda kv: tuple(int(x) for x in kv[0].split(".")))
    return "| rule | category | why |\n| --- | --- | --- |\n" + "".join(
        f"| {rule} | {cat} | {why.replace('<prefix>', prefix)} |\n" for rule, (cat, why) in rows)
