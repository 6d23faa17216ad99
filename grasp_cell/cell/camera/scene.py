"""A realism profile in the scene: the object's appearance (once per object), and per trial the
lights, the work surface's grey level, the top camera's bump and both cameras' sensor states
(:mod:`grasp_cell.cell.camera.sensor`), drawn from the trial's realism generator.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from grasp_cell.cell.camera.realism import (
    RealismProfile,
    calibration_generator,
    object_generator,
    trial_generator,
)
from grasp_cell.cell.camera.sensor import Sensor, camera_sensor

__all__ = ["SceneRealism"]


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


def _random_axis(rng: np.random.Generator) -> np.ndarray:
    v = rng.standard_normal(3)
    return v / max(float(np.linalg.norm(v)), 1e-12)


class SceneRealism:
    """A profile applied to one compiled cell: per-object appearance once, per-trial lights,
    surface, camera bump and the two sensors. The model's nominal values are kept and every trial
    starts from them (:meth:`restore`)."""

    def __init__(self, profile: RealismProfile, model: Any, names: Any, object_name: str | None,
                 top: str = "top", side: str = "side") -> None:
        self.profile = profile
        self.model = model
        self.top_id, self.side_id = names.cameras[top], names.cameras[side]
        self.object_geoms = sorted(names.object_geoms)
        table_mat = int(model.geom_matid[names.table_geom])
        self.table_mat = table_mat if table_mat >= 0 else None
        self._nominal = {
            "light_diffuse": model.light_diffuse.copy(), "light_dir": model.light_dir.copy(),
            "light_castshadow": model.light_castshadow.copy(),
            "headlight_ambient": np.array(model.vis.headlight.ambient),
            "headlight_diffuse": np.array(model.vis.headlight.diffuse),
            "mat_rgba": model.mat_rgba.copy(), "geom_rgba": model.geom_rgba.copy(),
            "cam_pos": model.cam_pos.copy(), "cam_quat": model.cam_quat.copy(),
        }
        a = profile.appearance
        if object_name is not None and a.object_grey is not None and self.object_geoms:
            gen = object_generator(profile, object_name)
            grey = gen.uniform(*a.object_grey)
            tint = 1.0 + a.object_tint * gen.uniform(-1.0, 1.0, 3)
            rgb = np.clip(grey * tint, 0.0, 1.0)
            for g in self.object_geoms:
                model.geom_rgba[g, :3] = rgb
            self._nominal["geom_rgba"] = model.geom_rgba.copy()
        self.sensors: dict[str, Sensor] = {}
        self.sensors[top] = camera_sensor(profile, model, self.top_id, colour=False, lens=True)
        self.sensors[side] = camera_sensor(profile, model, self.side_id, colour=True, lens=False)
        self.rng: np.random.Generator | None = None
        self._state: dict[str, tuple[float, float]] = {}

    def restore(self) -> None:
        """The model's nominal lights, colours and camera poses."""
        m, n = self.model, self._nominal
        m.light_diffuse[:] = n["light_diffuse"]
        m.light_dir[:] = n["light_dir"]
        m.light_castshadow[:] = n["light_castshadow"]
        m.vis.headlight.ambient[:] = n["headlight_ambient"]
        m.vis.headlight.diffuse[:] = n["headlight_diffuse"]
        m.mat_rgba[:] = n["mat_rgba"]
        m.geom_rgba[:] = n["geom_rgba"]
        m.cam_pos[:] = n["cam_pos"]
        m.cam_quat[:] = n["cam_quat"]

    def begin_trial(self, placement_rng: np.random.Generator) -> None:
        """Draw this trial's lights, surface, camera bump and sensor states (fixed order)."""
        self.restore()
        rng = self.rng = trial_generator(placement_rng)
        m, p = self.model, self.profile
        lt, ap, ge = p.lighting, p.appearance, p.geometry
        if lt.intensity_sigma:
            f = math.exp(lt.intensity_sigma * rng.standard_normal())
            m.light_diffuse[:] = self._nominal["light_diffuse"] * f
            m.vis.headlight.diffuse[:] = self._nominal["headlight_diffuse"] * f
        if lt.direction_sigma_rad and m.nlight:
            for i in range(m.nlight):
                tilt = lt.direction_sigma_rad * math.sqrt(-2.0 * math.log(1.0 - rng.uniform()))  # Rayleigh
                d = self._nominal["light_dir"][i] / np.linalg.norm(self._nominal["light_dir"][i])
                perp = np.cross(d, _random_axis(rng))
                perp /= max(float(np.linalg.norm(perp)), 1e-12)
                m.light_dir[i] = math.cos(tilt) * d + math.sin(tilt) * perp
        if lt.ambient is not None:
            m.vis.headlight.ambient[:] = rng.uniform(*lt.ambient)
        if lt.shadows:
            m.light_castshadow[:] = 1
        if ap.table_grey is not None and self.table_mat is not None:
            m.mat_rgba[self.table_mat, :3] = rng.uniform(*ap.table_grey)
        if ge.bump_m:
            m.cam_pos[self.top_id] = self._nominal["cam_pos"][self.top_id] + rng.uniform(-ge.bump_m, ge.bump_m, 3)
        if ge.bump_rad:
            half = 0.5 * rng.uniform(-ge.bump_rad, ge.bump_rad)
            dq = np.r_[math.cos(half), math.sin(half) * _random_axis(rng)]
            q = _quat_mul(self._nominal["cam_quat"][self.top_id], dq)
            m.cam_quat[self.top_id] = q / np.linalg.norm(q)
        self._state = {cam: s.draw_frame_state(rng) for cam, s in self.sensors.items()}

    def frame(self, camera: str, image: np.ndarray) -> np.ndarray:
        """The sensor's read-out of an ideal frame of ``camera`` (the trial's noise stream)."""
        if self.rng is None:  # a frame before any trial (e.g. a preview): a fixed stream
            self.rng = calibration_generator(self.profile)
        exposure, blur = self._state.get(camera, (1.0, 0.0))
        return self.sensors[camera].apply(image, self.rng, exposure, blur)
