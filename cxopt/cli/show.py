"""``cxopt show RESULT --out FILE.png``: pictures of grasps, and CX-space slices (the ``viz`` extra)."""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..grasp import POSES, pose_joints, pregrasp_wrist, read_grasps
from ..grasp_hand import check_grasp_hand, urdf_warning
from .outputs import check_file, writing


def posed(grasp, pose: str, source, where: str = ""):
    """``grasp`` with its joints those of its ``pose`` (:func:`cxopt.grasp.pose_joints`); at
    the pregrasp, with the payloads and obstacles moved by −``wrist`` in the hand's frame
    (:func:`cxopt.grasp.pregrasp_wrist`: the hand root moved by it), the contact points with them."""
    if pose == "grasp":
        return grasp
    names = list(grasp.joints)
    joints = dict(zip(names, pose_joints(grasp, pose, names, source, where, "use another --pose").tolist()))
    wrist = pregrasp_wrist(grasp)
    if pose != "pregrasp" or not wrist.any():
        return replace(grasp, joints=joints)
    moved = lambda solids: [{**o, "position": (np.asarray(o["position"], float) - wrist).tolist()}  # noqa: E731
                            for o in solids]
    contacts = [replace(c, point=(np.asarray(c.point, float) - wrist).tolist()) for c in grasp.contacts]
    return replace(grasp, joints=joints, objects=moved(grasp.objects), obstacles=moved(grasp.obstacles),
                   contacts=contacts)


def register(sub):
    p = sub.add_parser(
        "show", help="draw grasps (hand, payloads, contacts) or a CX-space slice to a PNG",
        description="Draw the hand's collision shapes at the grasp's joints, the payloads, the contact points and "
                    "normals (arrows into the payload). One grasp, or a grid of several from a batch. With --slice, "
                    "draw a 2-D slice of the CX-space sets through the grasp instead.")
    p.add_argument("result", help="grasp file (.json or .jsonl)")
    p.add_argument("--out", required=True, help="PNG file to write")
    p.add_argument("--index", type=int, action="append", help="grasp to draw (0-based; repeatable for a grid)")
    p.add_argument("--max", type=int, default=9, help="without --index: draw the first MAX grasps (default 9)")
    p.add_argument("--renderer", default="auto", choices=("auto", "mujoco", "matplotlib"),
                   help="MuJoCo offscreen OpenGL, Matplotlib 3-D, or auto (MuJoCo if it can render here)")
    p.add_argument("--pose", default="grasp", choices=POSES,
                   help="the hand at the grasp's joints (default), at the file's pregrasp (open) or squeeze pose; "
                        "payloads and contacts as in the grasp (with a pregrasp's wrist move: where they "
                        "are in the moved hand's frame)")
    p.add_argument("--view", type=float, nargs=2, metavar=("AZIMUTH", "ELEVATION"),
                   help="camera direction [deg] (default: chosen to show the contacts)")
    p.add_argument("--slice", nargs=2, metavar=("COORD1", "COORD2"),
                   help="draw the CX-space sets on the plane of these two coordinates through the grasp")
    p.add_argument("--resolution", type=int, default=31, help="grid points per axis of a slice (default 31)")
    p.add_argument("--instance", help="instance (shipped name or TOML) of the slice (default: the grasp's)")
    return p


def run(args) -> int:
    check_file(args.out, "--out", (".png",), ignore_case=True)
    if args.slice:
        from ..viz.slice_data import check_resolution

        check_resolution(args.resolution, args.result)      # before the grasps are read
    from ..batch.skip import skipped_lines

    grasps = read_grasps(args.result, allow_empty=False)
    skip = skipped_lines(args.result)        # a batch file's task-error placeholders: no grasp to draw
    if args.index:
        for i in args.index:
            if not 0 <= i < len(grasps):
                raise InputError(args.result, "--index", f"{i} out of range (the file has {len(grasps)} grasps)")
            if i in skip:
                raise InputError(args.result, "--index", f"grasp {i} is a batch task's {skip[i]} line, not a grasp")
        indices = list(args.index)
    else:
        if args.max < 1:
            raise InputError(args.result, "--max", "must be >= 1")
        indices = [i for i in range(len(grasps)) if i not in skip][:args.max]
        if not indices:
            raise InputError(args.result, "", "no grasps in the file (only batch task errors)")
    for i in indices:                   # what needs the URDF, before the first picture
        where = f"grasp {i}: " if len(grasps) > 1 else ""
        grasp, grasps[i] = grasps[i], posed(grasps[i], args.pose, args.result, where)
        check_grasp_hand(grasp, args.result, where, () if args.pose == "grasp" else (args.pose,))
    if note := urdf_warning(grasps, indices, args.result):
        print(f"cxopt show: warning: {note}", file=sys.stderr)
    if args.slice:
        from ..viz.slices import slice_picture

        with writing(args.out, "--out"):
            slice_picture(grasps[indices[0]], args.slice[0], args.slice[1], args.out,
                          resolution=args.resolution, instance=args.instance, source=Path(args.result))
        print(f"wrote {args.out} (slice {args.slice[0]} × {args.slice[1]} through grasp {indices[0]})")
        return 0
    from ..viz.picture import grasp_picture

    with writing(args.out, "--out"):
        used = grasp_picture(grasps, indices, args.out, args.renderer, tuple(args.view) if args.view else None,
                             source=Path(args.result), pose="" if args.pose == "grasp" else args.pose)
    many = len(indices) > 1
    pose = "" if args.pose == "grasp" else f" at {'their' if many else 'its'} {args.pose} pose{'s' if many else ''}"
    print(f"wrote {args.out} ({len(indices)} grasp{'s' if many else ''}{pose}, {used} renderer)")
    return 0
