"""Camera and lighting realism: seeded, per-trial profiles that make the cell's world as hard as
the real one (the numbers of the shipped profiles are justified in docs/realism.md).

A :class:`RealismProfile` is a frozen, typed configuration of four parts:

- :class:`SensorConfig`: an 8-bit CCD after the render: per-trial exposure, vignetting, defocus
  blur, shot noise (Poisson in electrons, full well) + read noise, quantisation. Both the top
  (grey) and the side (RGB) cameras get it: vision and grading read noisy frames;
- :class:`LightingConfig`: the key light's intensity and direction and the ambient (head)
  light, drawn per trial and written into the model's light fields; shadows on or off;
- :class:`AppearanceConfig`: the object's grey level and tint (drawn once per object: objects
  "varied in colour") and the work surface's grey level (per trial), through geom/material rgba;
- :class:`GeometryConfig`: radial lens distortion of the top camera (an OpenCV remap, applied to
  the calibration images too, so Appendix C's four-point calibration is re-run under it) and a
  small camera bump per trial after calibration (robosuite's bounds, 1 cm and 0.087 rad, are the
  ``harsh`` profile's).

``clean`` is every parameter at its neutral value: :func:`active` returns None for it and the
cell never calls into this module (today's cell, byte for byte).

Determinism: each trial's draws come from :func:`trial_generator`, a generator derived from the
state the placement generator has when the trial starts (a SHA-256 of its state, keyed by a fixed
tag through :class:`numpy.random.SeedSequence`), which neither consumes nor shifts the placement
or policy draws. So a trial's noise is a function of its seed, and runs stay resumable.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import statistics
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from grasp_cell._io import read_toml
from grasp_cell.errors import ConfigError
from grasp_cell.registry import Registry

__all__ = ["AppearanceConfig", "GeometryConfig", "LightingConfig", "PROFILES", "RealismProfile",
           "SensorConfig", "Sensor", "active", "describe", "distortion_maps", "load_profile",
           "object_generator", "profile_from_dict", "trial_generator"]

_TRIAL_TAG = 0x5EA1  # spawn-key tag of the per-trial realism generator
_OBJECT_TAG = 0x0BC7  # ... of an object's appearance
_CALIB_TAG = 0xCA1B  # ... of the calibration images' noise

Range = tuple[float, float]


@dataclass(frozen=True)
class SensorConfig:
    """The camera after the lens: what turns the render into an 8-bit CCD frame.

    Pipeline per frame: blur (defocus, Gaussian of sigma drawn per trial in ``blur_px``) ->
    vignetting (``cos^4``-like fall-off, ``vignetting`` of the light lost at the image corner) x
    exposure (lognormal, ``exposure_sigma`` per trial) -> electrons (full scale 255 = ``full_well_e``)
    with shot noise (Poisson, as a Gaussian of variance = mean) and read noise (``read_noise_e``
    rms) -> quantised to ``bits`` and saturated at full scale.
    """

    full_well_e: float = 0.0  #: electrons at full scale (255); 0 = no shot noise
    read_noise_e: float = 0.0  #: rms electrons of the read-out (amplifier + ADC)
    exposure_sigma: float = 0.0  #: per-trial log-normal spread of exposure x gain (1 sigma, relative)
    vignetting: float = 0.0  #: fraction of the light lost at the image corner [0, 1)
    blur_px: Range = (0.0, 0.0)  #: defocus blur sigma [px], drawn uniformly per trial
    bits: int = 8  #: ADC bits (the frame stays 0..255)

    @property
    def neutral(self) -> bool:
        return (self.full_well_e == 0 and self.read_noise_e == 0 and self.exposure_sigma == 0
                and self.vignetting == 0 and self.blur_px == (0.0, 0.0) and self.bits == 8)

    def noise_dn(self, level: float) -> float:
        """Expected rms noise [DN] of a flat patch at grey ``level`` [DN], quantisation included."""
        var = 0.0
        if self.full_well_e > 0:
            k = 255.0 / self.full_well_e  # DN per electron
            var = level * k + (self.read_noise_e * k) ** 2
        step = 255.0 / (2**self.bits - 1)
        return math.sqrt(var + step**2 / 12.0)


@dataclass(frozen=True)
class LightingConfig:
    """The scene's lights per trial (model fields ``light_diffuse``, ``light_dir``, headlight)."""

    intensity_sigma: float = 0.0  #: per-trial log-normal spread of the lights' diffuse intensity
    direction_sigma_rad: float = 0.0  #: tilt of the key light from its MJCF direction (Rayleigh scale)
    ambient: Range | None = None  #: headlight ambient level, drawn uniformly per trial; None: the scene's
    shadows: bool = False  #: the lights cast shadows (about 4x the render time per frame, measured)

    @property
    def neutral(self) -> bool:
        return (self.intensity_sigma == 0 and self.direction_sigma_rad == 0 and self.ambient is None
                and not self.shadows)


@dataclass(frozen=True)
class AppearanceConfig:
    """Colours: the object's per object, the work surface's per trial (``rgba`` in the model)."""

    object_grey: Range | None = None  #: object reflectance [0, 1], drawn once per object; None: its own rgba
    object_tint: float = 0.0  #: relative spread of the object's r, g, b around its grey level
    table_grey: Range | None = None  #: reflectance of the black surface and backdrop, per trial

    @property
    def neutral(self) -> bool:
        return self.object_grey is None and self.object_tint == 0 and self.table_grey is None


@dataclass(frozen=True)
class GeometryConfig:
    """The top camera's lens and mount."""

    distortion: float = 0.0  #: radial distortion at the image corner (relative; < 0 barrel)
    bump_m: float = 0.0  #: camera shift after calibration, uniform in +-this per axis [m], per trial
    bump_rad: float = 0.0  #: camera turn after calibration about a random axis, uniform in +-this [rad]

    @property
    def neutral(self) -> bool:
        return self.distortion == 0 and self.bump_m == 0 and self.bump_rad == 0


@dataclass(frozen=True)
class RealismProfile:
    """One realism profile (see the module docstring); ``clean`` is the default-constructed one."""

    name: str = "clean"
    description: str = "today's cell: a noiseless render under the scene's fixed lights"
    seed: int = 0  #: seeds the per-object appearance and the calibration images' noise
    calibration_error_mm: float = 1.0  #: stated bound on the calibration's mean check error [mm]
    sensor: SensorConfig = field(default_factory=SensorConfig)
    lighting: LightingConfig = field(default_factory=LightingConfig)
    appearance: AppearanceConfig = field(default_factory=AppearanceConfig)
    geometry: GeometryConfig = field(default_factory=GeometryConfig)

    @property
    def clean(self) -> bool:
        """True when the profile changes nothing: the cell skips this module altogether."""
        return (self.sensor.neutral and self.lighting.neutral and self.appearance.neutral
                and self.geometry.neutral)

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly (run.json records it)."""
        return json.loads(json.dumps(dataclasses.asdict(self)))

    def digest(self) -> str:
        """16 hex of the parameters (the name and description excluded)."""
        d = self.to_dict()
        d.pop("name"), d.pop("description")
        return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]


#: The shipped profiles. ``paper``: an early-1990s monochrome 8-bit CCD camera of the Sony XC-77
#: class with a C-mount f/1.4-2 lens under lab lighting; ``harsh``: robosuite-scale randomisation.
#: docs/realism.md gives the source and the assumption behind every number.
PROFILES: Registry[RealismProfile] = Registry("--realism", {
    "clean": RealismProfile(),
    "paper": RealismProfile(
        name="paper",
        description="an early-1990s 8-bit CCD (Sony XC-77 class, f/1.4-2 lens) in a lab: docs/realism.md",
        calibration_error_mm=1.5,
        sensor=SensorConfig(full_well_e=40000.0, read_noise_e=50.0, exposure_sigma=0.03,
                            vignetting=0.25, blur_px=(0.3, 0.8), bits=8),
        lighting=LightingConfig(intensity_sigma=0.08, direction_sigma_rad=0.10, ambient=(0.2, 0.3),
                                shadows=False),
        appearance=AppearanceConfig(object_grey=(0.45, 0.95), object_tint=0.15, table_grey=(0.02, 0.06)),
        geometry=GeometryConfig(distortion=-0.01, bump_m=0.001, bump_rad=0.002),
    ),
    "harsh": RealismProfile(
        name="harsh",
        description="robosuite DomainRandomizationWrapper-scale: 1 cm / 0.087 rad camera bump, "
                    "dark objects, shadows, a noisy sensor",
        calibration_error_mm=3.0,
        sensor=SensorConfig(full_well_e=8000.0, read_noise_e=60.0, exposure_sigma=0.10,
                            vignetting=0.45, blur_px=(0.5, 1.5), bits=8),
        lighting=LightingConfig(intensity_sigma=0.25, direction_sigma_rad=0.35, ambient=(0.1, 0.35),
                                shadows=True),
        appearance=AppearanceConfig(object_grey=(0.15, 0.95), object_tint=0.35, table_grey=(0.02, 0.12)),
        geometry=GeometryConfig(distortion=-0.03, bump_m=0.01, bump_rad=0.087),
    ),
}, hint=" or a TOML profile file")

#: units of each parameter, for ``grasp-cell realism --list``
UNITS: dict[str, str] = {
    "seed": "", "calibration_error_mm": "mm",
    "full_well_e": "e-", "read_noise_e": "e- rms", "exposure_sigma": "relative (log-normal sigma)",
    "vignetting": "fraction lost at the corner", "blur_px": "px (Gaussian sigma, min max)", "bits": "bits",
    "intensity_sigma": "relative (log-normal sigma)", "direction_sigma_rad": "rad",
    "ambient": "level 0..1 (min max)", "shadows": "on/off",
    "object_grey": "reflectance 0..1 (min max)", "object_tint": "relative", "table_grey": "reflectance 0..1 (min max)",
    "distortion": "relative at the corner (<0 barrel)", "bump_m": "m (+- per axis)", "bump_rad": "rad (+-)",
}

_SECTIONS = {"sensor": SensorConfig, "lighting": LightingConfig, "appearance": AppearanceConfig,
             "geometry": GeometryConfig}
#: parameters that may be negative (the others are noise levels, spreads, bounds: >= 0)
_SIGNED = {"distortion"}
#: parameters bounded to [0, 1]
_UNIT = {"vignetting", "object_grey", "table_grey", "ambient", "object_tint"}


def active(profile: RealismProfile | None) -> RealismProfile | None:
    """The profile, or None where it changes nothing (the cell then skips realism entirely)."""
    return None if profile is None or profile.clean else profile


def describe(profile: RealismProfile) -> list[str]:
    """Every parameter of ``profile`` as ``section.key = value unit`` lines."""
    lines = [f"{profile.name}: {profile.description}"]
    for key in ("seed", "calibration_error_mm"):
        lines.append(f"  {key} = {getattr(profile, key)} {UNITS[key]}".rstrip())
    for section in _SECTIONS:
        part = getattr(profile, section)
        for f in fields(part):
            value = getattr(part, f.name)
            shown = "none" if value is None else (list(value) if isinstance(value, tuple) else value)
            lines.append(f"  {section}.{f.name} = {shown} [{UNITS[f.name]}]")
    return lines


# ---- loading and validation ---------------------------------------------------------------------


def _value(raw: Any, f: dataclasses.Field, where: str) -> Any:
    key, default = f.name, f.default
    if key == "bits":
        if isinstance(raw, bool) or not isinstance(raw, int) or not 1 <= raw <= 8:
            raise ConfigError(f"{where}: {key} = {raw!r} must be an integer from 1 to 8")
        return raw
    if key == "shadows":
        if not isinstance(raw, bool):
            raise ConfigError(f"{where}: {key} = {raw!r} must be true or false")
        return raw
    is_range = isinstance(default, tuple) or default is None
    if is_range:
        if not (isinstance(raw, list) and len(raw) == 2):
            raise ConfigError(f"{where}: {key} = {raw!r} must be [min, max]")
        vals = tuple(_number(v, key, where) for v in raw)
        if vals[0] > vals[1]:
            raise ConfigError(f"{where}: {key} = {raw!r}: min > max")
        return vals
    return _number(raw, key, where)


def _number(raw: Any, key: str, where: str) -> float:
    if isinstance(raw, bool) or not isinstance(raw, (int, float)):
        raise ConfigError(f"{where}: {key} = {raw!r} must be a number")
    v = float(raw)
    if not math.isfinite(v):
        raise ConfigError(f"{where}: {key} = {raw!r} must be finite")
    if key in _SIGNED:
        if abs(v) >= 0.2:
            raise ConfigError(f"{where}: {key} = {raw!r} must be within (-0.2, 0.2)")
    elif v < 0:
        raise ConfigError(f"{where}: {key} = {raw!r} must be >= 0")
    if key in _UNIT and v > 1 or key == "vignetting" and v >= 1:
        raise ConfigError(f"{where}: {key} = {raw!r} must be within [0, 1)")
    if key == "bump_rad" and v > 0.5:
        raise ConfigError(f"{where}: {key} = {raw!r} must be <= 0.5 rad")
    return v


def profile_from_dict(data: dict[str, Any], source: str = "profile", name: str = "custom") -> RealismProfile:
    """A profile from a TOML-like dict; raises ConfigError naming the first bad key."""
    top = {"name", "description", "seed", "calibration_error_mm", *_SECTIONS}
    unknown = sorted(set(data) - top)
    if unknown:
        raise ConfigError(f"{source}: unknown key {unknown[0]} (use {', '.join(sorted(top))})")
    kw: dict[str, Any] = {"name": name}
    for key in ("name", "description"):
        if key in data:
            if not isinstance(data[key], str) or not data[key].strip():
                raise ConfigError(f"{source}: {key} = {data[key]!r} must be a non-empty string")
            kw[key] = data[key]
    if "seed" in data:
        s = data["seed"]
        if isinstance(s, bool) or not isinstance(s, int) or s < 0:
            raise ConfigError(f"{source}: seed = {s!r} must be an integer >= 0")
        kw["seed"] = s
    if "calibration_error_mm" in data:
        kw["calibration_error_mm"] = _number(data["calibration_error_mm"], "calibration_error_mm", source)
    for section, cls in _SECTIONS.items():
        raw = data.get(section, {})
        where = f"{source}: [{section}]"
        if not isinstance(raw, dict):
            raise ConfigError(f"{where}: expected a table, got {raw!r}")
        known = {f.name: f for f in fields(cls)}
        bad = sorted(set(raw) - set(known))
        if bad:
            raise ConfigError(f"{where}: unknown key {bad[0]} (use {', '.join(known)})")
        kw[section] = cls(**{k: _value(v, known[k], f"{source}: {section}") for k, v in raw.items()})
    return RealismProfile(**kw)


def load_profile(spec: str | os.PathLike[str] | RealismProfile | None) -> RealismProfile:
    """A shipped profile by name (``clean``, ``paper``, ``harsh``) or a TOML file's; None: clean."""
    if spec is None:
        return PROFILES["clean"]
    if isinstance(spec, RealismProfile):
        return spec
    if str(spec) in PROFILES:
        return PROFILES[str(spec)]
    path = Path(spec)
    if path.suffix.lower() != ".toml":
        raise ConfigError(f"--realism {spec}: give a profile ({', '.join(PROFILES)}) or a .toml file")
    data = read_toml(path)
    return profile_from_dict(data, str(path), name=path.stem)


# ---- generators ---------------------------------------------------------------------------------


def trial_generator(rng: np.random.Generator) -> np.random.Generator:
    """The realism generator of the trial whose placement generator is ``rng`` (read, not drawn)."""
    state = json.dumps(rng.bit_generator.state, sort_keys=True, default=str).encode()
    words = np.frombuffer(hashlib.sha256(state).digest(), dtype=np.uint32)
    return np.random.default_rng(np.random.SeedSequence(words.tolist(), spawn_key=(_TRIAL_TAG,)))


def object_generator(profile: RealismProfile, object_name: str) -> np.random.Generator:
    """The generator of one object's appearance: a function of the profile's seed and the name."""
    words = np.frombuffer(hashlib.sha256(object_name.encode()).digest(), dtype=np.uint32)
    return np.random.default_rng(np.random.SeedSequence([profile.seed, *words.tolist()], spawn_key=(_OBJECT_TAG,)))


def calibration_generator(profile: RealismProfile) -> np.random.Generator:
    """The generator of the calibration images' sensor noise."""
    return np.random.default_rng(np.random.SeedSequence(profile.seed, spawn_key=(_CALIB_TAG,)))


# ---- the sensor ---------------------------------------------------------------------------------

# Unit-variance normal quantiles at the 256 byte levels: a frame's noise costs one random byte per
# pixel (the render is 8-bit; the noise is ~1 DN, so 256 levels are far finer than the output's).
_Z = np.array([statistics.NormalDist().inv_cdf((i + 0.5) / 256.0) for i in range(256)])
_Z = (_Z / _Z.std()).astype(np.float32).reshape(1, 256)


def distortion_maps(width: int, height: int, focal_px: float, distortion: float
                    ) -> tuple[np.ndarray, np.ndarray]:
    """cv2.remap maps of radial lens distortion: the distorted pixel (x_d, y_d) shows the ideal
    image at ``c + (p_d - c)(1 + k r_d^2)``, r_d normalised by the focal length, with k set so
    that the image corner moves by ``distortion`` (relative; < 0 barrel)."""
    cx, cy = (width - 1) / 2.0, (height - 1) / 2.0
    r2c = (cx**2 + cy**2) / focal_px**2
    k = (1.0 / (1.0 + distortion) - 1.0) / r2c
    xs, ys = np.meshgrid(np.arange(width, dtype=np.float32) - cx, np.arange(height, dtype=np.float32) - cy)
    s = 1.0 + k * (xs**2 + ys**2) / focal_px**2
    return (cx + xs * s).astype(np.float32), (cy + ys * s).astype(np.float32)


def undistort_points(points: np.ndarray, width: int, height: int, focal_px: float, distortion: float
                     ) -> np.ndarray:
    """(N, 2) distorted pixels -> where the ideal (pinhole) camera sees the same points."""
    c = np.array([(width - 1) / 2.0, (height - 1) / 2.0])
    r2c = float(c @ c) / focal_px**2
    k = (1.0 / (1.0 + distortion) - 1.0) / r2c
    d = np.atleast_2d(points) - c
    return c + d * (1.0 + k * np.sum(d**2, axis=1, keepdims=True) / focal_px**2)


class Sensor:
    """One camera's sensor (and, for the top camera, lens distortion) as a post-process.

    ``shape`` is the frame's (H, W) or (H, W, 3); the vignetting map (and the distortion maps,
    when ``distortion_maps`` is given) are computed once here.
    """

    def __init__(self, config: SensorConfig, shape: tuple[int, ...], focal_px: float,
                 maps: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        self.config = config
        self.shape = shape
        self.maps = maps
        h, w = shape[:2]
        cx, cy = (w - 1) / 2.0, (h - 1) / 2.0
        xs, ys = np.meshgrid(np.arange(w) - cx, np.arange(h) - cy)
        # natural vignetting cos^4 of the field angle, scaled so the corner loses ``vignetting``
        c4 = (1.0 + (xs**2 + ys**2) / focal_px**2) ** -2
        c4_corner = (1.0 + (cx**2 + cy**2) / focal_px**2) ** -2
        v = 1.0 - config.vignetting * (1.0 - c4) / (1.0 - c4_corner) if config.vignetting else np.ones_like(c4)
        v = v.astype(np.float32)
        self.vignette = np.repeat(v[:, :, None], shape[2], axis=2) if len(shape) == 3 else v
        fw = config.full_well_e
        self._k = 255.0 / fw if fw > 0 else 0.0  # DN per electron
        self._read_var = (config.read_noise_e * self._k) ** 2
        self._levels = 2**config.bits - 1
        self._read: np.ndarray | None = None

    def draw_frame_state(self, rng: np.random.Generator) -> tuple[float, float]:
        """The per-trial (exposure factor, blur sigma [px]) of this sensor."""
        c = self.config
        exposure = float(math.exp(c.exposure_sigma * rng.standard_normal())) if c.exposure_sigma else 1.0
        blur = float(rng.uniform(*c.blur_px)) if c.blur_px[1] > 0 else 0.0
        return exposure, blur

    def apply(self, image: np.ndarray, rng: np.random.Generator, exposure: float = 1.0, blur: float = 0.0
              ) -> np.ndarray:
        """The frame this sensor would read out of the ideal ``image`` (uint8, ``self.shape``)."""
        img = image
        if self.maps is not None:
            img = cv2.remap(img, self.maps[0], self.maps[1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        if blur > 0:
            img = cv2.GaussianBlur(img, (0, 0), blur)
        s = cv2.multiply(img, self.vignette, scale=exposure, dtype=cv2.CV_32F)  # light on the pixel [DN]
        if self._k > 0 or self._read_var > 0:
            # one random byte per pixel, straight from the bit generator (8x faster than rng.bytes)
            raw = rng.bit_generator.random_raw(-(-img.size // 8)).view(np.uint8)[: img.size]
            z = cv2.LUT(raw.reshape(img.shape), _Z)
            # shot noise: variance = mean electrons, in DN k * s; read noise adds k^2 r^2
            sigma = cv2.sqrt(cv2.scaleAdd(s, self._k, self._read_map()))
            cv2.accumulateProduct(sigma, z, s)  # s += sigma * z
        if self._levels != 255:
            step = 255.0 / self._levels
            s = np.round(s / step) * step
        # saturate at zero and full scale, round to 8 bits (convertScaleAbs rounds and clips at 255)
        return cv2.convertScaleAbs(cv2.max(s, 0.0))

    def _read_map(self) -> np.ndarray:
        if self._read is None:
            self._read = np.full(self.shape, self._read_var, np.float32)
        return self._read


def _camera_sensor(profile: RealismProfile, model: Any, camera_id: int, colour: bool, lens: bool) -> Sensor:
    """The :class:`Sensor` of a compiled model's camera (its MJCF resolution and fovy)."""
    w, h = (int(v) for v in model.cam_resolution[camera_id])
    focal = 0.5 * h / math.tan(0.5 * math.radians(float(model.cam_fovy[camera_id])))
    g = profile.geometry
    # float maps: measured faster here than OpenCV's fixed-point ones (8 against 14 ms a frame)
    maps = distortion_maps(w, h, focal, g.distortion) if lens and g.distortion else None
    return Sensor(profile.sensor, (h, w, 3) if colour else (h, w), focal, maps)


def calibration_filter(profile: RealismProfile, model: Any, camera: str = "top") -> Callable[[np.ndarray], np.ndarray]:
    """RGB render -> the grey frame ``profile``'s top camera reads (lens and sensor, nominal
    exposure and the profile's mid blur), for the calibration images; noise from
    :func:`calibration_generator`, one stream over the whole calibration."""
    sensor = _camera_sensor(profile, model, int(model.camera(camera).id), colour=False, lens=True)
    rng = calibration_generator(profile)
    blur = 0.5 * sum(profile.sensor.blur_px)

    def post(rgb: np.ndarray) -> np.ndarray:
        return sensor.apply(cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY), rng, 1.0, blur)

    return post


# ---- the scene ----------------------------------------------------------------------------------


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
        self.sensors[top] = _camera_sensor(profile, model, self.top_id, colour=False, lens=True)
        self.sensors[side] = _camera_sensor(profile, model, self.side_id, colour=True, lens=False)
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
