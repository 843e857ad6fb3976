"""Turning a :class:`~cxopt.nlp.build.Problem` into an Ipopt solver, optionally compiled to C.

With ``jit`` the functions Ipopt calls every iteration (objective and constraints, and their
exact derivatives by CasADi's AD: objective gradient, constraint Jacobian, Lagrangian Hessian)
are generated as C, cut into
files of straight-line parts (:mod:`cxopt.nlp.csplit`), compiled with the system C compiler
(``$CC``, default gcc), the files in parallel, and loaded; the shared library is kept in a disk
cache keyed by the source's hash (``<cache root>/nlp``, :func:`cxopt.paths.cache_root`), so a
second process skips the compilation. Any failure (no compiler, a compile error or timeout, oracles
too large to compile in reasonable time) falls back to CasADi's interpreted functions, recorded
in :attr:`CompiledNLP.jit_error`.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np

from .. import paths
from ..environment import positive_int
from . import csplit
from .ipopt_check import raise_for_options

IPOPT_DEFAULTS = {"print_level": 0, "sb": "yes", "tol": 1e-8, "max_iter": 150,
                  "mu_strategy": "adaptive"}
CFLAGS = ["-O1", "-fPIC"]
# Larger oracles are interpreted: gcc's time grows with the source (about 15 k CasADi
# instructions per second of wall time on 2 cores, split by :mod:`cxopt.nlp.csplit`), so the
# box and mesh programmes of the Allegro (3–9 M instructions) would take 4–10 minutes.
JIT_MAX_INSTRUCTIONS = positive_int("CXOPT_JIT_MAX_INSTRUCTIONS", 2000000)   # a bad value: InputError
COMPILE_TIMEOUT = 600.0  # [s]
# called with one line before a compilation starts (the CLI prints it on stderr); None: silent
COMPILE_NOTICE = None


def jit_default() -> bool:
    """JIT on unless ``CXOPT_JIT`` is ``0``/``false``/``no``."""
    return os.environ.get("CXOPT_JIT", "1").strip().lower() not in ("0", "false", "no", "off")


def use_jit(jit) -> bool:
    """A ``jit`` argument resolved: True or False as given, None :func:`jit_default`; anything
    else is an :class:`~cxopt.errors.InputError`."""
    if jit is None:
        return jit_default()
    if not isinstance(jit, (bool, np.bool_)):
        from ..errors import InputError

        raise InputError(None, "jit", f"must be True, False or None (the CXOPT_JIT variable), got {jit!r}")
    return bool(jit)


def cache_dir() -> Path:
    """Compiled NLP libraries: ``<cache root>/nlp`` (:func:`cxopt.paths.cache_root`)."""
    return paths.cache_dir("nlp")


@dataclass
class CompiledNLP:
    """A problem with its solver. ``jit``: compiled C functions in use; ``jit_error``: why not
    (empty if not requested or fine); ``compile_time`` [s] (0 on a disk-cache hit)."""

    problem: object
    solver: ca.Function
    ipopt_options: dict
    jit: bool
    jit_error: str
    compile_time: float
    geometry: ca.Function
    nlp: dict = field(default_factory=dict)        # the nlpsol programme (x, p, f, g)
    oracles: dict = field(default_factory=dict)    # nlpsol's grad_f / jac_g / hess_lag options given
    variants: dict = field(default_factory=dict)   # option sets -> solver (Ipopt's, an SQP's; same functions)
    _geometry_call: object = field(default=None, repr=False, compare=False)   # :meth:`contact_geometry`'s call, layouts

    def derivative_oracles(self) -> dict:
        """``grad_f``, ``jac_g``, ``hess_lag`` (Ipopt's triangle): the functions a solver made
        for this programme is given, those in :attr:`oracles` over the first solver's own."""
        return {**{opt: self.solver.get_function(name) for opt, name in
                   (("grad_f", "nlp_grad_f"), ("jac_g", "nlp_jac_g"), ("hess_lag", "nlp_hess_l"))},
                **self.oracles}

    def contact_geometry(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The candidates' contact points shape=(3, c) [m], normals shape=(3, c) and distances
        shape=(1, c) [m] at configuration ``x`` (:attr:`geometry` called in place, new arrays;
        one buffer per programme, so not for threads sharing it: cxopt's workers are processes)."""
        if self._geometry_call is None:
            from .inplace import InPlace

            sps = [self.geometry.sparsity_out(i) for i in range(self.geometry.n_out())]
            self._geometry_call = InPlace(self.geometry), [(sp.shape, *sp.get_triplet()) for sp in sps]
        call, layouts = self._geometry_call
        res = []
        for nz, (shape, r, c) in zip(call(x), layouts):
            a = np.zeros(shape)
            a[r, c] = nz
            res.append(a)
        return tuple(res)


def ipopt_options(form, mesh: bool = False) -> dict:
    """The Ipopt options of a first solve under ``form`` (``mesh``: of a programme that reads a
    mesh, :meth:`~cxopt.nlp.formulation.Formulation.ipopt_for`)."""
    opts = dict(IPOPT_DEFAULTS)
    opts.update(form.ipopt_for(mesh))
    opts["print_level"], opts["sb"] = 0, "yes"
    return opts


def _solver_options(opts: dict) -> dict:
    return {"ipopt": opts, "print_time": False, "error_on_fail": False, "calc_lam_p": False}


def make_solver(problem, jit: bool) -> CompiledNLP:
    """Build the Ipopt solver of ``problem`` (compiled functions if ``jit`` and possible).

    A programme that reads mesh splines (:mod:`cxopt.nlp.taps`) gets its tap data as extra
    parameters of the SX (and compiled) functions, which Ipopt then calls through MX functions
    that compute the data at each iterate."""
    lay = problem.layout
    z, g = lay.z(), lay.g()
    taps = problem.sym.taps
    nlp = {"x": z, "p": ca.vertcat(problem.p, taps.symbols) if taps else problem.p, "f": problem.f, "g": g}
    opts = ipopt_options(problem.formulation, bool(taps))
    t0 = time.perf_counter()
    err = ""
    oracles = None
    curvature = lay.curvature_mask()
    jac = _jacobian(lay)
    fg = None
    if jit:
        try:
            compiled = _compiled_functions(nlp, curvature, jac)
            oracles = {opt: compiled[name] for opt, name in zip(("grad_f", "jac_g", "hess_lag"), ORACLES)}
            fg = compiled["nlp_f"], compiled["nlp_g"]
        except Exception as exc:  # noqa: BLE001 - any compiler/loader failure means: interpret
            err = f"{type(exc).__name__}: {exc}"
    used_jit = oracles is not None
    if fg is not None and not taps:
        nlp = _external_programme(nlp, *fg)
    if oracles is None:
        oracles = {}
        if taps or not curvature.all() or any(b.x_jacobian is not None for b in lay.blocks.values()):
            funcs = _oracles(nlp, curvature, jac)
            oracles = {"grad_f": funcs[2], "jac_g": funcs[3], "hess_lag": funcs[4]}
            if not taps:   # CasADi differentiates f itself, as without a mask
                del oracles["grad_f"]
    if taps:
        nlp, oracles = _with_taps(nlp, oracles, problem.p, taps, fg)
    try:
        solver = ca.nlpsol("cxopt_nlp", "ipopt", nlp, {**_solver_options(opts), **oracles})
    except RuntimeError:
        raise_for_options(opts, problem.formulation)     # a bad option: which one, in which file
        raise
    compile_time = time.perf_counter() - t0
    sym = problem.sym
    cons = [sym.link_contact(lk, j) for lk, j in problem.candidates]
    pts = [c.point for c in cons]
    nrm = [c.normal for c in cons]
    dst = [c.distance for c in cons]
    geometry = taps.close("contact_geometry", [sym.x],
                          [ca.horzcat(*pts) if pts else ca.SX(3, 0), ca.horzcat(*nrm) if nrm else ca.SX(3, 0),
                           ca.horzcat(*dst) if dst else ca.SX(1, 0)], ["x"], ["points", "normals", "distances"])
    return CompiledNLP(problem, solver, opts, used_jit, err, compile_time, geometry, nlp, oracles)


def _external_programme(nlp: dict, f_ext: ca.Function, g_ext: ca.Function) -> dict:
    """The programme with f and g the compiled ones: MX calls of the externals. Their
    finite-difference derivatives (``enable_fd``) only let CasADi form its ``nlp_grad``, which
    the solve never calls (``calc_lam_p`` off; Ipopt's bound multipliers give lam_x); Ipopt's
    derivatives are the compiled oracles."""
    X, P = ca.MX.sym("x", nlp["x"].sparsity()), ca.MX.sym("p", nlp["p"].sparsity())
    return {"x": X, "p": P, "f": f_ext(X, P), "g": g_ext(X, P)}


def _with_taps(nlp: dict, oracles: dict, p, taps, fg=None) -> tuple[dict, dict]:
    """The programme and its oracles as MX functions of (x, p) alone: the tap data, computed
    from the iterate (:class:`~cxopt.nlp.taps.TapData`), appended to p before each SX or
    compiled function is called (``fg``: the compiled f and g, if any)."""
    z = nlp["x"]
    X, P = ca.MX.sym("x", z.sparsity()), ca.MX.sym("p", p.sparsity())
    pe = ca.vertcat(P, taps.values([z, p], [X, P]))
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", nlp["g"].numel(), 1)
    f_fn, g_fn = fg or (ca.Function("nlp_f_taps", [z, nlp["p"]], [nlp["f"]]),
                        ca.Function("nlp_g_taps", [z, nlp["p"]], [nlp["g"]]))
    f, g = f_fn(X, pe), g_fn(X, pe)
    closed = {
        "grad_f": ca.Function("nlp_grad_f", [X, P], oracles["grad_f"](X, pe), ["x", "p"], ["f", "grad_f_x"]),
        "jac_g": ca.Function("nlp_jac_g", [X, P], oracles["jac_g"](X, pe), ["x", "p"], ["g", "jac_g_x"]),
        "hess_lag": ca.Function("nlp_hess_l", [X, P, lam_f, lam_g], [oracles["hess_lag"](X, pe, lam_f, lam_g)],
                                ["x", "p", "lam_f", "lam_g"], ["hess_gamma_x_x"]),
    }
    return {"x": X, "p": P, "f": f, "g": g}, closed


# ---------------------------------------------------------------------------------------------
def _oracles(nlp: dict, curvature=None, jac=None) -> list[ca.Function]:
    """The five functions Ipopt needs, with CasADi's names and signatures. ``curvature``
    (shape=(m,), 0/1): rows whose second derivatives enter the Hessian (default all); ``jac``:
    ∂g/∂x (default CasADi's AD of g, :func:`_jacobian`)."""
    x, p, f, g = nlp["x"], nlp["p"], nlp["f"], nlp["g"]
    lam_f = ca.SX.sym("lam_f")
    lam_g = ca.SX.sym("lam_g", g.numel(), 1)
    keep = np.flatnonzero(np.ones(g.numel()) if curvature is None else np.asarray(curvature))
    lag = lam_f * f + (ca.dot(lam_g[keep], g[keep]) if len(keep) else 0)
    hess = ca.triu(ca.hessian(lag, x)[0])
    return [
        ca.Function("nlp_f", [x, p], [f], ["x", "p"], ["f"]),
        ca.Function("nlp_g", [x, p], [g], ["x", "p"], ["g"]),
        ca.Function("nlp_grad_f", [x, p], [f, ca.gradient(f, x)], ["x", "p"], ["f", "grad_f_x"]),
        ca.Function("nlp_jac_g", [x, p], [g, ca.jacobian(g, x) if jac is None else jac], ["x", "p"], ["g", "jac_g_x"]),
        ca.Function("nlp_hess_l", [x, p, lam_f, lam_g], [hess], ["x", "p", "lam_f", "lam_g"], ["hess_gamma_x_x"]),
    ]


def _jacobian(layout) -> ca.SX:
    """∂g/∂z of the layout's blocks, in their order: a block's written-out gradients where it has
    them (:meth:`~cxopt.nlp.blocks.Layout.written_jacobian`: the self-collision rows by the
    joints' twists), else AD — rows without curvature (clearance rows: each depends on a few
    joints) by one reverse sweep each, cheaper than CasADi's column colouring across the whole
    vector; runs of rows with curvature together."""
    z = layout.z()
    parts, run = [], []

    def flush():
        if run:
            parts.append(ca.jacobian(ca.vertcat(*run), z))
            run.clear()

    for b in layout.blocks.values():
        written = layout.written_jacobian(b)
        if written is not None:
            flush()
            parts.append(written)
        elif b.curvature:
            run.append(b.expr)
        else:
            flush()
            parts.extend(ca.jacobian(b.expr[i], z) for i in range(len(b)))
    flush()
    return ca.vertcat(*parts) if parts else ca.SX(0, z.numel())


ORACLES = ("nlp_grad_f", "nlp_jac_g", "nlp_hess_l")   # the compiled derivatives, by CasADi's names
COMPILED = ("nlp_f", "nlp_g", *ORACLES)


def _compiled_functions(nlp: dict, curvature, jac) -> dict[str, ca.Function]:
    """f, g and the derivative oracles as compiled C (disk cache), by CasADi's names
    (:data:`COMPILED`)."""
    lib = cache_dir() / f"nlp_{_cache_key(nlp, curvature, jac)}.so"
    if not _whole_library(lib):
        funcs = _oracles(nlp, curvature, jac)
        size = sum(fn.n_instructions() for fn in funcs)
        if size > JIT_MAX_INSTRUCTIONS:
            raise RuntimeError(f"{size} instructions > CXOPT_JIT_MAX_INSTRUCTIONS = {JIT_MAX_INSTRUCTIONS} "
                               "(the C source would take too long to compile)")
        sources = {}
        for fn in funcs:   # one file each (their helpers carry the file's prefix), compiled side by side
            cg = ca.CodeGenerator(f"{fn.name()}.c", {"with_header": False})
            cg.add(fn)
            sources.update(csplit.split_source(fn.name(), cg.dump()))
        if COMPILE_NOTICE is not None:
            COMPILE_NOTICE(f"cxopt: compiling the NLP's derivatives to C, once ({size // 1000} k CasADi "
                           f"instructions; kept in {lib.parent})")
        _compile(sources, lib)
    fd = {"enable_fd": True}    # f and g: see _external_programme
    return {name: ca.external(name, str(lib), fd if name in ("nlp_f", "nlp_g") else {}) for name in COMPILED}


def _whole_library(lib: Path) -> bool:
    """``lib`` is in the cache and whole: the SHA-256 it was written with (``<lib>.sha256``) or,
    for a library cached without one, an ELF file at least as long as its section headers say.
    A truncated or damaged library is compiled again: loading one kills the process (SIGBUS)."""
    try:
        data = lib.read_bytes()
    except OSError:
        return False
    digest = lib.with_name(lib.name + ".sha256")
    try:
        return digest.read_text().strip() == hashlib.sha256(data).hexdigest()
    except OSError:
        pass
    if len(data) < 64 or data[:4] != b"\x7fELF" or data[4] != 2 or data[5] != 1:   # 64-bit little-endian
        return False
    shoff, shentsize, shnum = int.from_bytes(data[40:48], "little"), data[58] | data[59] << 8, data[60] | data[61] << 8
    return shoff + shentsize * shnum <= len(data)


def _cache_key(nlp: dict, curvature, jac) -> str:
    """The compiled library's name: a hash of what determines its code — the programme (f, g
    and the Jacobian ``jac`` serialized: its written-out rows are no function of g's
    expression), the curvature mask, the compiler flags, CasADi's version and the code that
    derives and writes the oracles (this module and :mod:`cxopt.nlp.csplit`). Cheaper than
    generating the C (a cache hit then costs no code generation)."""
    fg = ca.Function("nlp_fg", [nlp["x"], nlp["p"]], [nlp["f"], nlp["g"], jac])
    h = hashlib.sha1(fg.serialize().encode())
    h.update(np.asarray(curvature, np.int8).tobytes())
    h.update(" ".join([*CFLAGS, ca.__version__]).encode())
    for module in (__file__, csplit.__file__):
        h.update(Path(module).read_bytes())
    return h.hexdigest()[:20]


def _compile(sources: dict[str, str], lib: Path) -> None:
    """Compile C ``sources`` (name -> text) into the shared library ``lib`` (atomically), the
    files in parallel on the machine's cores."""
    cc = os.environ.get("CC", "gcc")
    if shutil.which(cc) is None:
        raise RuntimeError(f"no C compiler ({cc})")
    lib.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        objects = []
        for name, text in sources.items():
            (Path(tmp) / f"{name}.c").write_text(text)
            objects.append(str(Path(tmp) / f"{name}.o"))

        def run(args):
            res = subprocess.run(args, capture_output=True, text=True, timeout=COMPILE_TIMEOUT)
            if res.returncode != 0:
                raise RuntimeError(f"{cc} failed: {res.stderr.strip()[:500]}")

        jobs = [[cc, *CFLAGS, "-c", o[:-2] + ".c", "-o", o] for o in objects]
        with ThreadPoolExecutor(max(1, min(len(jobs), os.cpu_count() or 1))) as pool:
            list(pool.map(run, jobs))
        out = Path(tmp) / "nlp.so"
        run([cc, "-shared", *objects, "-o", str(out), "-lm"])
        tmp_lib, tmp_digest = lib.with_suffix(f".{os.getpid()}.tmp"), lib.with_suffix(f".{os.getpid()}.sha256.tmp")
        shutil.copyfile(out, tmp_lib)
        tmp_digest.write_text(hashlib.sha256(tmp_lib.read_bytes()).hexdigest() + "\n")
        os.replace(tmp_digest, lib.with_name(lib.name + ".sha256"))
        os.replace(tmp_lib, lib)
