"""Hold tests of a batch of grasps: per-grasp records and success rates per instance."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import fields

from ..errors import InputError
from ..grasp import Grasp
from .hold import hold_test
from .params import STRING_CHOICES, HoldParams, check_params


def finite_or_none(x):
    """``x`` with NaN and ±inf floats (nested in dicts and lists) replaced by None (strict JSON)."""
    if isinstance(x, dict):
        return {k: finite_or_none(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [finite_or_none(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def grasp_record(index: int, grasp: Grasp, params: HoldParams, source=None) -> dict:
    """One JSON-ready record: the grasp's identity and its :class:`HoldResult` fields (None for
    quantities that do not apply, e.g. displacements of a grasp rejected for penetration)."""
    result = hold_test(grasp, params, source)
    worst_disp = max((r.displacement for r in result.directions), default=math.nan)
    worst_rot = max((r.rotation_deg for r in result.directions), default=math.nan)
    return finite_or_none({"index": index, "instance": grasp.instance, "hand": grasp.hand,
                           "verified": grasp.verified, "worst_displacement": worst_disp,
                           "worst_rotation_deg": worst_rot, **result.to_dict()})


def validate_grasps(grasps: list[Grasp], params: HoldParams = HoldParams(), source=None,
                    indices: list[int] | None = None,
                    progress: Callable[[dict], None] | None = None) -> list[dict]:
    """Hold-test ``grasps`` (or those at ``indices``); ``progress`` is called with each record."""
    out = []
    for i in (range(len(grasps)) if indices is None else indices):
        rec = grasp_record(i, grasps[i], params, source)
        out.append(rec)
        if progress:
            progress(rec)
    return out


def _rate(k: int, n: int) -> float | None:
    return k / n if n else None


def summarize(records: list[dict]) -> dict:
    """Success rates per instance and overall, of all grasps and of the verified ones."""
    groups: dict[str, list[dict]] = {}
    for r in records:
        groups.setdefault(r["instance"], []).append(r)

    def stats(rs: list[dict]) -> dict:
        ver = [r for r in rs if r["verified"]]
        k, kv = sum(r["passed"] for r in rs), sum(r["passed"] for r in ver)
        return {"grasps": len(rs), "passed": k, "success_rate": _rate(k, len(rs)),
                "verified": len(ver), "verified_passed": kv, "verified_success_rate": _rate(kv, len(ver)),
                "statuses": {s: sum(r["status"] == s for r in rs) for s in sorted({r["status"] for r in rs})},
                "mean_wall_time": sum(r["wall_time"] for r in rs) / len(rs) if rs else None}

    return {"instances": {name: stats(rs) for name, rs in sorted(groups.items())}, "total": stats(records)}


def params_with(overrides: list[str], source: str = "--set") -> HoldParams:
    """:class:`HoldParams` with ``KEY=VALUE`` overrides (numbers, true/false for flags,
    comma-separated numbers for the contact softness, e.g. ``hand_solref=0.01,1``, a name for
    ``squeeze``: ``balanced``, ``normals`` or ``file``, and for ``approach``: ``none`` or ``pregrasp``), each within its range (:func:`check_params`);
    :class:`InputError` (``source``, the key) otherwise."""
    kinds = {f.name: f.type for f in fields(HoldParams)}
    defaults = HoldParams()
    values = {}
    for item in overrides:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or key not in kinds:
            raise InputError(source, key or item, f"expected KEY=VALUE with KEY one of {', '.join(kinds)}")
        kind = kinds[key]
        try:
            if kind in (bool, "bool"):
                if text.lower() not in ("true", "false", "1", "0"):
                    raise ValueError
                values[key] = text.lower() in ("true", "1")
            elif kind in (str, "str"):
                choices = STRING_CHOICES[key]
                if text not in choices:
                    raise InputError(source, key, f"must be one of {', '.join(choices)}, got {text!r}")
                values[key] = text
                continue
            elif kind in (int, "int"):
                values[key] = int(text)
            elif isinstance(getattr(defaults, key), tuple):
                values[key] = tuple(float(t) for t in text.split(","))
                if len(values[key]) != len(getattr(defaults, key)):
                    raise InputError(source, key, f"needs {len(getattr(defaults, key))} comma-separated numbers")
            else:
                values[key] = float(text)
        except ValueError:
            raise InputError(source, key, f"bad value {text!r}") from None
    return check_params(HoldParams(**values), source)
