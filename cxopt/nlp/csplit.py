"""Cutting CasADi's generated C into pieces a C compiler handles in linear time, in parallel.

CasADi writes an SX function as one straight-line C function: a declaration of every work
variable (``casadi_real a0000, a0001, …;``), then one assignment per instruction. gcc's time on
one such function grows faster than its length (176 s at ``-O1`` for the 283 k-instruction
Jacobian of ``allegro_sphere``). :func:`split_source` moves the body into part functions of a
few thousand lines that share the work variables through one array, grouped into separate
files (compiled side by side); the Jacobian then takes 32–34 s of compiler time. The parts run
the same instructions in the same order: the results are bit-identical.
"""

from __future__ import annotations

import re

_HEAD = re.compile(r"^static int (casadi_f\d+)\(const casadi_real\*\* arg, casadi_real\*\* res, "
                   r"casadi_int\* iw, casadi_real\* w, int mem\) \{$")
_DECL = re.compile(r"^  casadi_real (a\d+(, a\d+)*);$")
_VAR = re.compile(r"\ba(\d+)\b")
# the statements CasADi's SX code generator writes in a body: assignments, guarded outputs
_STATEMENT = re.compile(r"^  (a\d+=.*;|if \(res\[\d+\]!=0\) .*;)$")
# and around a call of another function (a ``never_inline`` call node): its argument and result
# pointers into w, the copies in and out, the call; these stay in the driver, which has w and iw
_CALL = re.compile(r"^  ((arg|res)\[\d+\]=(w\+\d+|0);|w\[\d+\] = a\d+;|a\d+ = w\[\d+\];"
                   r"|if \(casadi_f\d+\(arg\+\d+, res\+\d+, iw, w\+\d+, 0\)\) return 1;)$")
# CasADi's preamble (includes, prefixed helper functions) ends here; exported symbols follow
_PREAMBLE_END = "/* Configuration this file was compiled with */"

LINES_PER_PART = 2000
LINES_PER_FILE = 30000


def split_source(name: str, source: str, lines_per_part: int = LINES_PER_PART,
                 lines_per_file: int = LINES_PER_FILE) -> dict[str, str]:
    """C files (file stem -> text) equivalent to CasADi's ``source`` of the function ``name``:
    the source with long straight-line bodies calling part functions, plus the files holding
    the parts (each with a copy of the preamble's helpers under its own symbol prefix). A source
    not in the expected form is returned whole, as one file."""
    lines = source.split("\n")
    if _PREAMBLE_END not in lines:
        return {name: source}
    preamble = lines[:lines.index(_PREAMBLE_END)]
    out: list[str] = []
    parts: list[list[str]] = []           # part functions' text, in call order
    i = 0
    while i < len(lines):
        head = _HEAD.match(lines[i])
        cut = _cut(lines, i, f"{name}_{head.group(1)}", lines_per_part) if head else None
        if cut is None:
            out.append(lines[i])
            i += 1
            continue
        driver, body_parts, i = cut
        out.extend(driver)
        parts.extend(body_parts)
    if not parts:
        return {name: source}
    files: dict[str, str] = {}
    group: list[str] = []
    for part in parts:
        group.extend(part)
        if len(group) >= lines_per_file or part is parts[-1]:
            stem = f"{name}_p{len(files)}"
            head = ["#define CASADI_CODEGEN_PREFIX", f"#define CODEGEN_PREFIX {stem}_"]
            files[stem] = "\n".join(head + preamble + group) + "\n"
            group = []
    return {name: "\n".join(out), **files}


def _cut(lines: list[str], start: int, prefix: str, per_part: int):
    """(the driver's lines, the part functions' lines, the index after the function) or None
    if the function is short or not in the expected form. Calls of other functions (their
    pointer set-up, copies and the call) stay in the driver, between the parts, in order."""
    j = start + 1
    n_vars = 0
    while j < len(lines) and _DECL.match(lines[j]):
        n_vars = max([n_vars] + [int(v) + 1 for v in _VAR.findall(lines[j])])
        j += 1
    body_start = j
    while j < len(lines) and lines[j] != "  return 0;":
        if not (_STATEMENT.match(lines[j]) or _CALL.match(lines[j])):
            return None
        j += 1
    if j + 1 >= len(lines) or lines[j + 1] != "}":
        return None
    body = lines[body_start:j]
    if len(body) <= per_part or n_vars == 0:
        return None

    def index(m):
        return f"a[{int(m.group(1))}]"   # a0009 -> a[9] (no octal literals)

    signature = "void {}(const casadi_real** arg, casadi_real** res, casadi_real* a)"
    names, parts, steps, chunk = [], [], [], []

    def close():
        if chunk:
            names.append(f"{prefix}_part{len(parts)}")
            parts.append([signature.format(names[-1]) + " {", *(_VAR.sub(index, ln) for ln in chunk), "}"])
            steps.append(f"  {names[-1]}(arg, res, a);")
            chunk.clear()

    for ln in body:
        if _CALL.match(ln):
            close()
            steps.append(_VAR.sub(index, ln))
        else:
            chunk.append(ln)
            if len(chunk) >= per_part:
                close()
    close()
    driver = [signature.format(name) + ";" for name in names]
    # the work variables live on the stack, one array (8 bytes each) shared by the parts
    driver += [lines[start], f"  casadi_real a[{n_vars}];", *steps, "  return 0;", "}"]
    return driver, parts, j + 2
