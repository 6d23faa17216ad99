"""``grasp-cell render`` and ``grasp-cell move``: look at the cell and drive the arm."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from grasp_cell.cli._args import add_realism_argument, check_output_file, make_parent, realism_from_args, seed_arg
from grasp_cell.errors import ConfigError


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``render`` and ``move`` commands."""
    p = sub.add_parser(
        "render",
        help="render the top or side camera to a PNG",
        description="Render a camera of the cell. top: the 768x576 8-bit grey image vision sees; "
        "side: the side camera's RGB view with the arm holding the object at the presentation pose.",
    )
    p.add_argument("--camera", choices=("top", "side", "overview"), default="top",
                   help="top (default): grey 768x576; side: RGB 640x480 at the presentation pose; "
                   "overview: RGB view of the whole cell")
    _object_args(p, default=DEFAULT_OBJECT)
    p.add_argument("--seed", type=seed_arg, default=0, help="seed of the object's placement (default 0)")
    p.add_argument("--out", type=Path, required=True, help="output PNG file (its folder is created)")
    add_realism_argument(p)
    p.set_defaults(func=_render)

    p = sub.add_parser(
        "move",
        help="move the arm from home to (X, Y, Z, THETA) and print the reached pose",
        description="Run one move in the cell from home and print the reached pose and error. "
        "Robot coordinates: metres, z = 0 at the table top; THETA in radians.",
    )
    for name in ("x", "y", "z"):
        p.add_argument(name, type=float, metavar=name.upper(), help=f"{name} [m]")
    p.add_argument("theta", type=float, metavar="THETA", help="wrist angle of the grasping line [rad]")
    _object_args(p)
    p.add_argument("--seed", type=seed_arg, default=0, help="seed of the object's placement (default 0)")
    p.add_argument("--json", action="store_true", help="print a JSON object instead of text")
    p.set_defaults(func=_move)


#: the object ``render`` shows when none is named: the same as ``grasp-cell trial``'s default
DEFAULT_OBJECT = "o1"
#: ``--object none``: the empty cell
NO_OBJECT = "none"


def _object_args(p: argparse.ArgumentParser, default: str | None = None) -> None:
    shown = f"default {default}; {NO_OBJECT}: the empty cell" if default else "default: none"
    p.add_argument("--object", default=default,
                   help=f"object name (box, cylinder, o1, ...) or STL/OBJ/PLY path ({shown})")
    p.add_argument("--mass", type=float, help="object mass [kg]")
    p.add_argument("--scale", type=float, help="mesh scale factor")


def _load_object(args: argparse.Namespace):  # -> ObjectSpec | None
    for field in ("mass", "scale"):
        value = getattr(args, field)
        if value is not None and not (math.isfinite(value) and value > 0):
            raise ConfigError(f"--{field} must be a positive number, got {value}")
    if args.object is None or args.object == NO_OBJECT:
        if args.mass is not None or args.scale is not None:
            raise ConfigError("--mass/--scale need --object")
        return None
    from grasp_cell.cell.objects.lookup import get_object  # owned by the objects subsystem

    return get_object(args.object, mass=args.mass, scale=args.scale)


def _render(args: argparse.Namespace) -> int:
    import cv2

    from grasp_cell.cell.action import Arm
    from grasp_cell.cell.workcell import Workcell

    # check the output before spending a simulation on it (cv2.imwrite raises on an unknown
    # extension and silently returns False on an unwritable path).
    check_output_file(args.out, "--out")
    if not cv2.haveImageWriter(str(args.out)):
        raise ConfigError(f"--out {args.out}: not an image file name OpenCV can write (use .png)")
    obj = _load_object(args)
    with Workcell(obj, realism=realism_from_args(args)) as cell:
        cell.reset(np.random.default_rng(args.seed))
        if args.camera == "side":
            arm = Arm(cell)
            if obj is not None:
                # a centred grasp across the object's frame x axis (the sim knows its pose).
                pos, quat = cell.object_pose()
                yaw = 2.0 * math.atan2(quat[3], quat[0]) + math.pi / 2
                yaw = math.atan2(math.sin(yaw), math.cos(yaw))
                arm.approach(float(pos[0]), float(pos[1]), yaw)
                arm.descend()
                arm.close()
                arm.lift()
            arm.present()
            image = cv2.cvtColor(cell.render_side(), cv2.COLOR_RGB2BGR)
        elif args.camera == "top":
            image = cell.render_top()
        else:
            image = cv2.cvtColor(cell.render(args.camera), cv2.COLOR_RGB2BGR)
    try:
        make_parent(args.out, "--out")
        written = cv2.imwrite(str(args.out), image)
    except OSError as exc:
        raise ConfigError(f"--out {args.out}: cannot write ({exc.strerror or exc})") from None
    if not written:
        raise ConfigError(f"--out {args.out}: cannot write the image")
    print(f"{args.out}: {args.camera} {image.shape[1]}x{image.shape[0]}")
    return 0


def _move(args: argparse.Namespace) -> int:
    from grasp_cell.cell.action import Arm
    from grasp_cell.cell.workcell import Workcell

    obj = _load_object(args)
    with Workcell(obj) as cell:
        cell.reset(np.random.default_rng(args.seed))
        result = Arm(cell).move(args.x, args.y, args.z, args.theta)
    if args.json:
        print(json.dumps(result.as_dict()))
    else:
        x, y, z, t = result.pose
        print(
            f"{'reached' if result.reached else 'FAILED'}: pose x={x:.4f} y={y:.4f} z={z:.4f} m "
            f"theta={t:.4f} rad; error {result.error_mm:.3f} mm {result.error_deg:.3f} deg; "
            f"sim {result.sim_s:.3f} s, wall {result.wall_s * 1e3:.1f} ms"
        )
    return 0 if result.reached else 1
