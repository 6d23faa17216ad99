"""A short video of a trial: the state recorded while the trial runs, rendered afterwards."""

from __future__ import annotations

from pathlib import Path

import imageio.v2 as imageio
import mujoco
import numpy as np

from grasp_cell.cell.workcell import Workcell
from grasp_cell.config import VIDEO_SUFFIXES, TrialConfig
from grasp_cell.errors import ConfigError


def check_video_path(path: str | Path) -> Path:
    """The video file name, or ConfigError for one no writer would take."""
    path = Path(path)
    if path.suffix.lower() not in VIDEO_SUFFIXES:
        raise ConfigError(f"--video {path}: give a video file name ending in .mp4 (or .mkv/.mov/.avi)")
    return path


class VideoRecorder:
    """Records the state every 1/fps of simulated time through MuJoCo's control callback (only
    while a video is asked for), and renders the frames afterwards on a scratch MjData, so the
    trial itself renders nothing extra."""

    def __init__(self, cell: Workcell, config: TrialConfig) -> None:
        self.cell, self.config = cell, config
        self.period = 1.0 / config.video_fps
        self.states: list[np.ndarray] = []
        self._next = 0.0
        self._active = False

    def _callback(self, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        if d.time + 1e-9 >= self._next:
            self.states.append(d.qpos.copy())
            self._next = d.time + self.period

    def start(self) -> None:
        """Start recording (after the object was placed)."""
        self._next = self.cell.data.time
        self.states.append(self.cell.data.qpos.copy())
        mujoco.set_mjcb_control(self._callback)
        self._active = True

    def stop(self) -> None:
        """Stop recording; safe to call twice."""
        if self._active:
            mujoco.set_mjcb_control(None)
            self._active = False
            self.states.append(self.cell.data.qpos.copy())

    def write(self, path: Path) -> None:
        """Render the recorded states from ``config.video_camera`` into ``path``."""
        m = self.cell.model
        w, h = self.config.video_size
        data = mujoco.MjData(m)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            writer = imageio.get_writer(str(path), fps=self.config.video_fps, macro_block_size=8)
        except Exception as exc:  # imageio reports a bad path or a missing ffmpeg as many types
            raise ConfigError(f"--video {path}: cannot write ({exc})") from None
        with writer, mujoco.Renderer(m, h, w) as renderer:
            for qpos in self.states:
                data.qpos[:] = qpos
                mujoco.mj_kinematics(m, data)
                mujoco.mj_camlight(m, data)
                renderer.update_scene(data, camera=self.config.video_camera)
                writer.append_data(renderer.render())
