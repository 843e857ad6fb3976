"""Compiling the NLP's functions to C: the split source gives the interpreted values exactly."""

from __future__ import annotations

import os
import shutil

import casadi as ca
import numpy as np
import pytest

from cxopt.nlp import compile as comp
from cxopt.nlp.csplit import split_source

needs_cc = pytest.mark.skipif(shutil.which("gcc") is None, reason="no C compiler")


def _function() -> ca.Function:
    """A long straight-line SX function with the operations the NLP uses."""
    x = ca.SX.sym("x", 5)
    e = x
    for _ in range(40):
        e = ca.vertcat(ca.sin(e[1:] * e[:-1]) + ca.sqrt(ca.fabs(e[0]) + 1), ca.fmax(e[0], 0.1) ** 2)
    e = ca.vertcat(e, ca.if_else(x[0] > 0.3, ca.exp(-x[1]), ca.log(1 + x[2] ** 2)))
    return ca.Function("fx", [x], [e, ca.jacobian(e, x)])


def test_split_keeps_every_statement_once():
    fn = _function()
    cg = ca.CodeGenerator("fx.c", {"with_header": False})
    cg.add(fn)
    src = cg.dump()
    files = split_source("fx", src, lines_per_part=50, lines_per_file=300)
    assert len(files) > 3 and "fx" in files
    statements = [ln for ln in src.splitlines() if ln.startswith("  a") and "=" in ln]
    moved = [ln for name, text in files.items() if name != "fx" for ln in text.splitlines() if ln.startswith("  a[")]
    assert len(moved) == len(statements)
    # a source not in CasADi's SX form is left whole
    assert split_source("other", "int f(void) { return 1; }\n") == {"other": "int f(void) { return 1; }\n"}


def _calling_function() -> ca.Function:
    """A long SX function with call nodes of a ``never_inline`` function between its
    straight-line runs (as the self-collision rows of :mod:`cxopt.nlp.sphere_box`)."""
    u = ca.SX.sym("u", 3)
    inner = ca.Function("inner", [u], [ca.sin(u) * u[0] + ca.exp(-u[2]), ca.sumsqr(u)], {"never_inline": True})
    x = ca.SX.sym("x", 5)
    e = x
    for k in range(30):
        e = ca.vertcat(ca.sin(e[1:] * e[:-1]) + ca.sqrt(ca.fabs(e[0]) + 1), ca.fmax(e[0], 0.1) ** 2)
        if k % 3 == 0:
            a, b = inner(e[k % 3:k % 3 + 3])
            e = ca.vertcat(e[:3] + a, e[3:] * b)
    return ca.Function("fc", [x], [e, ca.jacobian(e, x)])


@pytest.mark.parametrize("make", [_function, _calling_function], ids=["straight", "with calls"])
@needs_cc
def test_split_library_is_bit_identical_to_the_interpreter(tmp_path, make):
    fn = make()
    cg = ca.CodeGenerator(f"{fn.name()}.c", {"with_header": False})
    cg.add(fn)
    lib = tmp_path / f"{fn.name()}.so"
    files = split_source(fn.name(), cg.dump(), lines_per_part=50, lines_per_file=300)
    assert len(files) > 3
    comp._compile(files, lib)
    ext = ca.external(fn.name(), str(lib))
    for v in (np.linspace(0.1, 0.9, 5), np.array([0.5, -0.2, 0.3, 1.5, -0.7])):
        for a, b in zip(ext(v), fn(v)):
            assert np.array_equal(np.asarray(a), np.asarray(b))


@needs_cc
def test_compile_error_names_the_compiler(tmp_path):
    with pytest.raises(RuntimeError, match="failed"):
        comp._compile({"bad": "this is not C"}, tmp_path / "bad.so")


def test_cache_key_follows_the_programme():
    x, p = ca.SX.sym("x", 2), ca.SX.sym("p")
    nlp = {"x": x, "p": p, "f": ca.sumsqr(x - p), "g": ca.vertcat(x[0] * x[1], ca.sin(x[0]))}
    jac = ca.jacobian(nlp["g"], x)
    key = comp._cache_key(nlp, np.ones(2), jac)
    assert key == comp._cache_key(dict(nlp), np.ones(2), ca.jacobian(nlp["g"], x))   # deterministic
    assert key != comp._cache_key(nlp, np.array([1, 0]), jac)                        # curvature mask
    assert key != comp._cache_key({**nlp, "g": ca.vertcat(x[0] * x[1], ca.cos(x[0]))}, np.ones(2), jac)
    assert key != comp._cache_key(nlp, np.ones(2), 2 * jac)      # a Jacobian written out, not g's AD


@needs_cc
def test_a_compilation_is_announced_once(monkeypatch, tmp_path):
    from cxopt.instance import load_instance
    from cxopt.nlp.build import build_nlp

    lines = []
    monkeypatch.setattr(comp, "COMPILE_NOTICE", lines.append)
    monkeypatch.setattr(comp, "cache_dir", lambda: tmp_path)
    inst = load_instance("paper_utah_mit_sphere")
    assert build_nlp(inst, "optimal", jit=True, cache=False).compiled.jit
    assert build_nlp(inst, "optimal", jit=True, cache=False).compiled.jit      # from the disk cache
    assert len(lines) == 1 and "compiling" in lines[0] and str(tmp_path) in lines[0]


@needs_cc
def test_a_damaged_library_in_the_cache_is_compiled_again(monkeypatch, tmp_path):
    """A truncated or altered library in the cache is compiled again (loading a truncated one
    killed the process with SIGBUS); one cached without its digest is checked as an ELF file."""
    from cxopt.instance import load_instance
    from cxopt.nlp.build import build_nlp

    lines = []
    monkeypatch.setattr(comp, "COMPILE_NOTICE", lines.append)
    monkeypatch.setattr(comp, "cache_dir", lambda: tmp_path)
    inst = load_instance("paper_utah_mit_sphere")
    assert build_nlp(inst, "optimal", jit=True, cache=False).compiled.jit
    (lib,) = tmp_path.glob("nlp_*.so")
    whole = lib.read_bytes()

    def put(data: bytes) -> None:     # a new file, as a damaged copy would be: the loaded one stays mapped
        (tmp_path / "new").write_bytes(data)
        os.replace(tmp_path / "new", lib)

    assert comp._whole_library(lib) and (tmp_path / (lib.name + ".sha256")).is_file()
    put(whole[: len(whole) // 2])                                    # truncated
    assert not comp._whole_library(lib)
    (tmp_path / (lib.name + ".sha256")).unlink()                     # and no digest: the ELF check
    assert not comp._whole_library(lib)
    put(whole)
    assert comp._whole_library(lib)                                  # whole, without its digest
    put(whole[: len(whole) // 2])
    nlp = build_nlp(inst, "optimal", jit=True, cache=False)
    assert nlp.compiled.jit and len(lines) == 2 and lib.read_bytes() == whole
    flipped = bytearray(whole)
    flipped[len(whole) // 3] ^= 0xFF                                 # altered, its digest kept
    put(bytes(flipped))
    assert not comp._whole_library(lib)


@needs_cc
def test_compiled_programme_takes_the_interpreted_iterates(monkeypatch, tmp_path):
    """f, g and the derivatives compiled: the same Ipopt iterates as interpreted, and CasADi's
    finite-difference ``nlp_grad`` (which only lets it build the MX programme) is never called."""
    from cxopt.instance import load_instance
    from cxopt.nlp.build import build_nlp
    from cxopt.cxspace import CXSpace
    from cxopt.pipeline.warmstart import WarmStarter

    monkeypatch.setattr(comp, "cache_dir", lambda: tmp_path)
    inst = load_instance("paper_utah_mit_sphere")
    fast, slow = (build_nlp(inst, "optimal", jit=j, cache=False) for j in (True, False))
    assert fast.compiled.jit and set(fast.compiled.nlp) == {"x", "p", "f", "g"}
    for w in WarmStarter(inst).starts(2, 0):
        a, b = (n.solve(CXSpace(inst).point(w.x), contacts=w.contacts) for n in (fast, slow))
        assert a.iterations == b.iterations and a.status == b.status
        assert np.allclose(a.z, b.z, atol=1e-9) and a.stats["n_call_nlp_grad"] == 0
