#!/usr/bin/env python
"""What of the cell's MJCF MuJoCo Warp accepts: one row per case, measured.

Each case compiles the cell (through MjSpec, never editing the files), hands it to
``mujoco_warp.put_model``, steps 2 worlds from the home keyframe with the object resting, and
reports accepted / refused (the exception's one line), the warnings, and the largest difference
of qpos from MuJoCo's C ``mj_step`` after the same steps. Cases: the soft pads (condim 4,
torsional friction, priority), the gripper (tendon position actuator with force range, joint
equality, armature, solreflimit, gravcomp), a one-hull object, a many-piece object, a CoACD
decomposition of a mesh file (``--mesh``), the option noslip_iterations, and the cameras
(top and side rendered by Warp's ray tracer against the OpenGL images: grey-level difference).

    python scripts/warp_probe.py --mesh /path/to/mesh.stl --out out/warp_probe
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from pathlib import Path

import cv2
import mujoco
import numpy as np

from grasp_cell._io import write_atomic
from grasp_cell.cell.control import Trial
from grasp_cell.cell.engines.batch import BatchCell, BatchConfig, import_warp
from grasp_cell.cell.objects import lookup as objects
from grasp_cell.cell.workcell import PAD_GEOMS, Workcell, compile_cell
from grasp_cell.config import WorkcellConfig


def features(m: mujoco.MjModel) -> dict:
    """The MJCF features of a compiled cell that a physics engine has to support."""
    pads = [m.geom(n) for n in PAD_GEOMS]
    return {"condims": sorted({int(c) for c in m.geom_condim}), "pad_priority": int(pads[0].priority[0]),
            "pad_friction": [float(v) for v in pads[0].friction], "pad_solref": [float(v) for v in pads[0].solref],
            "equality": [mujoco.mjtEq(int(t)).name for t in m.eq_type],
            "actuator_trn": sorted({mujoco.mjtTrn(int(t)).name for t in m.actuator_trntype}),
            "actuator_forcelimited": int(m.actuator_forcelimited.sum()),
            "gravcomp_bodies": int((m.body_gravcomp > 0).sum()), "mesh_geoms": int((m.geom_type == 7).sum()),
            "integrator": mujoco.mjtIntegrator(m.opt.integrator).name, "cone": mujoco.mjtCone(m.opt.cone).name,
            "impratio": float(m.opt.impratio), "noslip_iterations": int(m.opt.noslip_iterations),
            "cameras": [m.camera(i).name for i in range(m.ncam)]}


def probe(name: str, m: mujoco.MjModel, steps: int = 50) -> dict:
    """put_model + ``steps`` steps of 2 worlds against MuJoCo C; the row of the case."""
    wp, mjw = import_warp()
    row: dict = {"case": name, **features(m)}
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    mujoco.mj_forward(m, d)
    with warnings.catch_warnings(record=True) as caught, wp.ScopedDevice("cpu"):
        warnings.simplefilter("always")
        try:
            wm = mjw.put_model(m)
            cfg = BatchConfig()
            wd = mjw.put_data(m, d, nworld=2, nconmax=cfg.nconmax, njmax=cfg.njmax)
            t = time.perf_counter()
            for _ in range(steps):
                mjw.step(wm, wd)
            wp.synchronize()
            row["warp_step_s"] = round((time.perf_counter() - t) / steps, 4)
            mujoco.mj_step(m, d, steps)
            q = wd.qpos.numpy()
            row["accepted"] = True
            row["max_qpos_diff_vs_c"] = float(np.max(np.abs(q[0] - d.qpos)))
            row["worlds_equal"] = bool(np.array_equal(q[0], q[1]))
            row["finite"] = bool(np.all(np.isfinite(q)))
        except Exception as exc:  # noqa: BLE001 - the probe reports what Warp refuses
            row["accepted"] = False
            row["error"] = f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"
        row["warnings"] = sorted({str(w.message).splitlines()[0][:160] for w in caught})
        if row.get("accepted"):
            row["max_nefc"] = int(wd.nefc.numpy().max())
            row["nacon"] = int(wd.nacon.numpy()[0])
    return row


def cameras(obj_name: str) -> dict:
    """Top and side images of one placed object: Warp's ray tracer vs MuJoCo's OpenGL renderer."""
    trial = Trial(obj_name)
    trial.cell.reset(np.random.default_rng(0))
    bc = BatchCell(trial, BatchConfig(worlds=1))
    s = bc.state.arrays
    d = trial.cell.data
    s["qpos"][0], s["qvel"][0], s["ctrl"][0] = d.qpos, d.qvel, d.ctrl
    out = {}
    for cam in ("top", "side"):
        gl = trial.cell.render(cam)
        t = time.perf_counter()
        warp_img = bc.render_worlds(cam, [0])[0]
        dt = time.perf_counter() - t
        g1, g2 = (cv2.cvtColor(x, cv2.COLOR_RGB2GRAY).astype(int) for x in (gl, warp_img))
        out[cam] = {"shape": list(gl.shape), "grey_mean_gl": round(float(g1.mean()), 2),
                    "grey_mean_warp": round(float(g2.mean()), 2),
                    "grey_abs_diff_mean": round(float(np.abs(g1 - g2).mean()), 3),
                    "grey_abs_diff_max": int(np.abs(g1 - g2).max()),
                    "px_differ_gt_10": int((np.abs(g1 - g2) > 10).sum()),
                    "above_threshold_60_differ": int(((g1 > 60) != (g2 > 60)).sum()),
                    "warp_render_s": round(dt, 3)}
        cv2.imwrite(str(Path(ARGS.out) / f"{cam}_gl.png"), cv2.cvtColor(gl, cv2.COLOR_RGB2BGR))
        cv2.imwrite(str(Path(ARGS.out) / f"{cam}_warp.png"), cv2.cvtColor(warp_img, cv2.COLOR_RGB2BGR))
    trial.close()
    return out


def main(argv: list[str] | None = None) -> int:
    global ARGS
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--mesh", default=None, help="a non-convex mesh file (CoACD-decomposed) to probe")
    p.add_argument("--mass", type=float, default=0.2, help="its mass [kg] (default 0.2)")
    p.add_argument("--scale", type=float, default=None, help="its scale to metres (default: as stored)")
    p.add_argument("--out", default="out/warp_probe", help="output folder")
    ARGS = p.parse_args(argv)
    Path(ARGS.out).mkdir(parents=True, exist_ok=True)
    cfg = WorkcellConfig()
    cases = [("o2 (one hull)", compile_cell(objects.get_object("o2"), cfg)),
             ("cup (12 convex pieces)", compile_cell(objects.get_object("cup"), cfg))]
    if ARGS.mesh:
        obj = objects.get_object(ARGS.mesh, mass=ARGS.mass, scale=ARGS.scale)
        cases.append((f"{Path(ARGS.mesh).name} (CoACD: {len(obj.pieces)} pieces)", compile_cell(obj, cfg)))
    noslip = compile_cell(objects.get_object("o2"), cfg)
    noslip.opt.noslip_iterations = 3
    cases.append(("o2, noslip_iterations 3", noslip))
    rows = [probe(name, m) for name, m in cases]
    for r in rows:
        print(json.dumps(r), flush=True)
    result = {"cases": rows, "cameras": cameras("o2")}
    print(json.dumps(result["cameras"]), flush=True)
    write_atomic(Path(ARGS.out) / "warp_probe.json", json.dumps(result, indent=1) + "\n")
    return 0


ARGS: argparse.Namespace

if __name__ == "__main__":
    with Workcell():  # the scene alone compiles (fails early with the scene's own error)
        pass
    sys.exit(main())
