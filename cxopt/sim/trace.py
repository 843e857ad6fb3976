"""One push of the hold test, traced: how a grasp loses its payload.

    python -m cxopt.sim.trace FILE [--index I] [--direction=-z] [--times 0,80,320,1280,2000] [--set KEY=VALUE ...]

Runs :func:`cxopt.sim.hold.settle` on grasp I of the grasp file, then the push along one of
:data:`~cxopt.sim.params.DIRECTIONS` exactly as :func:`~cxopt.sim.hold.hold_test` does, and
prints at the given times [ms] each payload's displacement [mm] from its pose in the file and the
normal force [N] of every body pair in contact (hand link–payload, payload–payload), and when a
payload first moved ``max_displacement`` away. ``--set`` overrides a
:class:`~cxopt.sim.params.HoldParams` field as ``cxopt validate --set`` does (e.g. the contact
settings of an older run, to trace it again).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field

import numpy as np

from ..batch.skip import skipped_lines
from ..errors import CxoptError
from ..grasp import Grasp, read_grasps
from .batch import params_with
from .hold import push, settle
from .params import DIRECTIONS, HoldParams
from ..cli.parser import OneLineParser, doc_summary


@dataclass
class TraceRow:
    """The state ``t_ms`` [ms] into the push: ``displacement`` [m] per payload name, ``forces``
    [N] normal force per contacting body pair ``"a|b"`` (names sorted)."""

    t_ms: float
    displacement: dict[str, float]
    forces: dict[str, float] = field(default_factory=dict)


@dataclass
class Trace:
    """The traced push: ``rows`` at the asked times, ``escape_ms`` [ms] when the worst payload
    first moved ``max_displacement`` away (None if never), and the direction's final
    ``displacement`` [m] / ``rotation_deg`` (those of :func:`hold_test`)."""

    direction: str
    rows: list[TraceRow]
    escape_ms: float | None
    displacement: float
    rotation_deg: float


def _pair_forces(mujoco, model, data) -> dict[str, float]:
    f6 = np.zeros(6)
    out: dict[str, float] = {}
    for j in range(data.ncon):
        c = data.contact[j]
        a, b = (model.body(model.geom_bodyid[g]).name for g in (c.geom1, c.geom2))
        mujoco.mj_contactForce(model, data, j, f6)
        key = "|".join(sorted((a, b)))
        out[key] = out.get(key, 0.0) + float(f6[0])
    return out


def trace_push(grasp: Grasp, direction: str, times_ms, params: HoldParams = HoldParams(),
               source=None) -> Trace | None:
    """Trace the push of ``grasp`` along ``direction`` (a key of DIRECTIONS); None when the hold
    test stops before any push (rejected for penetration, or unstable while settling)."""
    st, _ = settle(grasp, params, source)
    if st is None:
        return None
    sm = st.sm
    at = {max(0, round(t * 1e-3 / params.timestep)): float(t) for t in times_ms}
    rows: list[TraceRow] = []
    escape: list[float] = []

    def row(k, d):
        disp = {n: float(np.linalg.norm(d.qpos[a][:3] - st.ref[a][:3]))
                for n, a in zip(sm.payload_names, sm.payload_qadr)}
        if not escape and max(disp.values()) >= params.max_displacement:
            escape.append(k * params.timestep * 1e3)
        if k in at:
            rows.append(TraceRow(at[k], disp, _pair_forces(st.mujoco, sm.model, d)))

    row(0, st.data)
    disp, rot = push(st, DIRECTIONS[direction], params, on_step=row)
    return Trace(direction, rows, escape[0] if escape else None, disp, rot)


def format_trace(trace: Trace) -> str:
    """The trace as a text table: one line per time, displacements [mm] and forces [N]."""
    lines = [f"push {trace.direction}: worst displacement {trace.displacement * 1e3:.1f} mm, "
             f"rotation {trace.rotation_deg:.1f} deg; "
             + (f"a payload passed the limit at {trace.escape_ms:.0f} ms" if trace.escape_ms is not None
                else "no payload passed the limit")]
    for r in trace.rows:
        disp = "  ".join(f"{n} {v * 1e3:.1f} mm" for n, v in r.displacement.items())
        forces = ", ".join(f"{k} {v:.2f}" for k, v in sorted(r.forces.items()))
        lines.append(f"t {r.t_ms:6.0f} ms  {disp}  |  normal forces [N]: {forces or '-'}")
    return "\n".join(lines)


def main(argv=None) -> int:
    p = OneLineParser(prog="python -m cxopt.sim.trace", description=doc_summary(__doc__))
    p.add_argument("file", help="a grasp file (.json / .jsonl)")
    p.add_argument("--index", type=int, default=0, help="which grasp of the file (0-based)")
    p.add_argument("--direction", choices=list(DIRECTIONS), default="+x",
                   help="the push (write --direction=-z for the negative ones)")
    p.add_argument("--times", default="0,80,320,1280,2000", help="comma-separated times [ms] into the push")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a HoldParams field, as cxopt validate --set (e.g. --set impratio=1)")
    a = p.parse_args(argv)
    try:
        params = params_with(a.overrides)
    except CxoptError as e:
        print(f"cxopt: {e}", file=sys.stderr)
        return 2
    try:
        times = [float(t) for t in a.times.split(",") if t.strip()]
    except ValueError:
        print(f"cxopt: --times: not a comma-separated list of numbers: {a.times!r}", file=sys.stderr)
        return 2
    limit = 1e3 * params.force_time
    outside = [t for t in times if not 0.0 <= t <= limit]
    if outside or not times:
        print(f"cxopt: --times: each time must lie in the push, 0 to {limit:g} ms"
              + (f" (got {outside[0]:g})" if outside else " (none given)"), file=sys.stderr)
        return 2
    try:
        grasps = read_grasps(a.file)
        if not 0 <= a.index < len(grasps):
            print(f"cxopt: {a.file}: no grasp {a.index} (the file has {len(grasps)})", file=sys.stderr)
            return 2
        skip = skipped_lines(a.file)      # a batch file's task-error placeholder: no grasp to push
        if a.index in skip:
            print(f"cxopt: {a.file}: grasp {a.index} is a batch task's {skip[a.index]} line, not a grasp",
                  file=sys.stderr)
            return 2
        trace = trace_push(grasps[a.index], a.direction, times, params, source=a.file)
    except CxoptError as e:   # a bad file, a missing URDF link, no MuJoCo
        print(f"cxopt: {e}", file=sys.stderr)
        return 2
    if trace is None:
        print(f"grasp {a.index}: the hold test stops before the push (penetration or unstable settle)")
        return 0
    print(format_trace(trace))
    return 0


if __name__ == "__main__":
    sys.exit(main())
