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
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from grasp_cell._io import read_toml
from grasp_cell.errors import ConfigError
from grasp_cell.registry import Registry

__all__ = ["PROFILES", "AppearanceConfig", "GeometryConfig", "LightingConfig", "RealismProfile",
           "SensorConfig", "active", "check_parameters", "describe",
           "first_difference", "load_profile", "object_generator", "profile_from_dict", "trial_generator"]

_TRIAL_TAG = 0x5EA1  # spawn-key tag of the per-trial realism generator
_OBJECT_TAG = 0x0BC7  # ... of an object's appearance
_CALIB_TAG = 0xCA1B  # ... of the calibration images' noise

Range = tuple[float, float]

#: parameter kinds: a number, an optional [min, max] range (None: the scene's own), an integer, a switch
_NUMBER, _RANGE, _OPT_RANGE, _INT, _BOOL = "number", "range", "optional range", "integer", "switch"


def _meta(unit: str, bounds: tuple[float, float], doc: str, kind: str = _NUMBER,
          off: float | None = None) -> dict[str, Any]:
    """A parameter's metadata: its unit, physical ``bounds`` (inclusive; a range's two ends each),
    a doc with the bounds' justification, and ``off``, a neutral value allowed outside the bounds
    (0 = no shot noise). Read by :func:`check_parameters` alone."""
    return {"unit": unit, "bounds": bounds, "doc": doc, "kind": kind, "off": off}


def _bounds_text(f: dataclasses.Field) -> str:
    lo, hi = f.metadata["bounds"]
    off = f.metadata["off"]
    text = f"[{lo:g}, {hi:g}] {f.metadata['unit']}".rstrip()
    return text if off is None else f"{text}, or {off:g} (off)"


def _number(value: Any, f: dataclasses.Field, key: str, shown: Any = None) -> float:
    """``value`` as a float within ``f``'s bounds; ``shown``: the whole value in the error (a range's)."""
    meta, shown = f.metadata, value if shown is None else shown
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ConfigError(f"{key} = {shown!r}: must be a number in {_bounds_text(f)}")
    v = float(value)
    lo, hi = meta["bounds"]
    # NaN fails both comparisons: refused with the range
    if not (lo <= v <= hi) and not (meta["off"] is not None and v == meta["off"]):
        raise ConfigError(f"{key} = {shown!r}: must be within {_bounds_text(f)}")
    return v


def check_parameters(part: Any, section: str) -> None:
    """The one validator of realism parameters: every field of ``part`` (a profile or one of its
    sections) with metadata against its kind and physical bounds; a ConfigError names the key
    (``section.key``), the value and the range. Every way to make a profile (Python, a TOML file,
    ``realism --check``, a run.json read on resume) constructs the dataclasses, which call this."""
    for f in fields(part):
        if not f.metadata:
            continue
        value, kind = getattr(part, f.name), f.metadata["kind"]
        key = f"{section}.{f.name}" if section else f.name
        if kind == _BOOL:
            if not isinstance(value, (bool, np.bool_)):
                raise ConfigError(f"{key} = {value!r}: must be true or false")
        elif kind == _INT:
            lo, hi = f.metadata["bounds"]
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not lo <= value <= hi:
                raise ConfigError(f"{key} = {value!r}: must be an integer in [{lo}, {hi}]")
        elif kind in (_RANGE, _OPT_RANGE):
            if value is None and kind == _OPT_RANGE:
                continue
            if not isinstance(value, (tuple, list)) or len(value) != 2:
                raise ConfigError(f"{key} = {value!r}: must be [min, max], each in {_bounds_text(f)}")
            lo_v, hi_v = (_number(v, f, key, list(value)) for v in value)
            if lo_v > hi_v:
                raise ConfigError(f"{key} = {value!r}: min > max")
        else:
            _number(value, f, key)


class _Section:
    """A part of a profile whose defaults are the clean cell: it changes nothing where every
    parameter is at its default (so a new parameter needs no change here)."""

    @property
    def neutral(self) -> bool:
        return self == type(self)()


@dataclass(frozen=True)
class SensorConfig(_Section):
    """The camera after the lens: what turns the render into an 8-bit CCD frame.

    Pipeline per frame: blur (defocus, Gaussian of sigma drawn per trial in ``blur_px``) ->
    vignetting (``cos^4``-like fall-off, ``vignetting`` of the light lost at the image corner) x
    exposure (lognormal, ``exposure_sigma`` per trial) -> electrons (full scale 255 = ``full_well_e``)
    with shot noise (Poisson, as a Gaussian of variance = mean) and read noise (``read_noise_e``
    rms) -> quantised to ``bits`` and saturated at full scale.
    """

    full_well_e: float = field(default=0.0, metadata=_meta(
        "e-", (1e3, 1e6),
        "electrons at full scale (255); 0 = no shot noise. CCD pixels hold from a few thousand "
        "(small interline pixels) to a few 10^5 e- (large scientific ones)", off=0.0))
    read_noise_e: float = field(default=0.0, metadata=_meta(
        "e- rms", (0.0, 1000.0),
        "rms electrons of the read-out (amplifier + ADC): 1990s video CCDs 20-100 e-; 1000 e- is "
        "ten times the worst"))
    exposure_sigma: float = field(default=0.0, metadata=_meta(
        "relative (log-normal sigma)", (0.0, 1.0),
        "per-trial log-normal spread of exposure x gain (1 sigma): 1 is a factor e per trial, "
        "beyond what an auto-gain camera lets through"))
    vignetting: float = field(default=0.0, metadata=_meta(
        "fraction lost at the corner", (0.0, 0.9),
        "fraction of the light lost at the image corner: cos^4 of a wide C-mount lens loses about "
        "half; 0.9 leaves the corner nearly black"))
    blur_px: Range = field(default=(0.0, 0.0), metadata=_meta(
        "px (Gaussian sigma, min max)", (0.0, 10.0),
        "defocus blur sigma, drawn uniformly per trial: a focused lens is under 1 px; 10 px already"
        " smears the object's edge over a tenth of its width", kind=_RANGE))
    bits: int = field(default=8, metadata=_meta(
        "bits", (1, 8),
        "ADC bits (the frame stays 0..255)", kind=_INT))

    def __post_init__(self) -> None:
        check_parameters(self, "sensor")


    def noise_dn(self, level: float) -> float:
        """Expected rms noise [DN] of a flat patch at grey ``level`` [DN], quantisation included."""
        var = 0.0
        if self.full_well_e > 0:
            k = 255.0 / self.full_well_e  # DN per electron
            var = level * k + (self.read_noise_e * k) ** 2
        step = 255.0 / (2**self.bits - 1)
        return math.sqrt(var + step**2 / 12.0)


@dataclass(frozen=True)
class LightingConfig(_Section):
    """The scene's lights per trial (model fields ``light_diffuse``, ``light_dir``, headlight)."""

    intensity_sigma: float = field(default=0.0, metadata=_meta(
        "relative (log-normal sigma)", (0.0, 1.0),
        "per-trial log-normal spread of the lights' diffuse intensity: 1 is a factor e, more than "
        "lab lamps drift"))
    direction_sigma_rad: float = field(default=0.0, metadata=_meta(
        "rad", (0.0, 0.8),
        "tilt of the key light from its MJCF direction (Rayleigh scale): 0.8 rad puts the mean tilt"
        " near 1 rad, a lamp lighting the table almost sideways"))
    ambient: Range | None = field(default=None, metadata=_meta(
        "level 0..1 (min max)", (0.0, 1.0),
        "headlight ambient level, drawn uniformly per trial (MuJoCo's light levels are 0..1); none:"
        " the scene's", kind=_OPT_RANGE))
    shadows: bool = field(default=False, metadata=_meta(
        "on/off", (0, 1),
        "the lights cast shadows (about 4x the render time per frame, measured)", kind=_BOOL))

    def __post_init__(self) -> None:
        check_parameters(self, "lighting")



@dataclass(frozen=True)
class AppearanceConfig(_Section):
    """Colours: the object's per object, the work surface's per trial (``rgba`` in the model)."""

    object_grey: Range | None = field(default=None, metadata=_meta(
        "reflectance 0..1 (min max)", (0.0, 1.0),
        "object reflectance, drawn once per object (a reflectance is a fraction); none: its own "
        "rgba", kind=_OPT_RANGE))
    object_tint: float = field(default=0.0, metadata=_meta(
        "relative", (0.0, 1.0),
        "relative spread of the object's r, g, b around its grey level (1: a channel from 0 to "
        "twice the grey)"))
    table_grey: Range | None = field(default=None, metadata=_meta(
        "reflectance 0..1 (min max)", (0.0, 1.0),
        "reflectance of the black surface and backdrop, per trial; none: the scene's", kind=_OPT_RANGE))

    def __post_init__(self) -> None:
        check_parameters(self, "appearance")



@dataclass(frozen=True)
class GeometryConfig(_Section):
    """The top camera's lens and mount."""

    distortion: float = field(default=0.0, metadata=_meta(
        "relative at the corner (<0 barrel)", (-0.15, 0.15),
        "radial distortion at the image corner: C-mount lenses of the time a few percent; 15 % is a"
        " fisheye's"))
    bump_m: float = field(default=0.0, metadata=_meta(
        "m (+- per axis)", (0.0, 0.05),
        "camera shift after calibration, uniform in +-this per axis, per trial: robosuite's harsh "
        "bound is 1 cm; 5 cm is a knocked mount, beyond it the object can leave the top camera's "
        "view of the work area"))
    bump_rad: float = field(default=0.0, metadata=_meta(
        "rad (+-)", (0.0, 0.5),
        "camera turn after calibration about a random axis, uniform in +-this: robosuite's 0.087 "
        "rad is harsh; 0.5 rad turns the work area out of the view"))

    def __post_init__(self) -> None:
        check_parameters(self, "geometry")



@dataclass(frozen=True)
class RealismProfile:
    """One realism profile (see the module docstring); ``clean`` is the default-constructed one."""

    name: str = "clean"
    description: str = "today's cell: a noiseless render under the scene's fixed lights"
    seed: int = field(default=0, metadata=_meta(
        "", (0, 2**63 - 1),
        "seeds the per-object appearance and the calibration images' noise (a SeedSequence entropy "
        "word)", kind=_INT))
    calibration_error_mm: float = field(default=1.0, metadata=_meta(
        "mm", (0.0, 20.0),
        "stated bound on the calibration's mean check error: a tenth of the jaw's 4-6 cm span is 5 "
        "mm; 20 mm would miss most objects"))
    sensor: SensorConfig = field(default_factory=SensorConfig)
    lighting: LightingConfig = field(default_factory=LightingConfig)
    appearance: AppearanceConfig = field(default_factory=AppearanceConfig)
    geometry: GeometryConfig = field(default_factory=GeometryConfig)

    def __post_init__(self) -> None:
        for key in ("name", "description"):
            value = getattr(self, key)
            if not isinstance(value, str) or not value.strip():
                raise ConfigError(f"realism {key} = {value!r}: must be a non-empty string")
        check_parameters(self, "")
        for section, cls in _SECTIONS.items():
            if not isinstance(getattr(self, section), cls):
                raise ConfigError(f"realism {section} = {getattr(self, section)!r}: must be a {cls.__name__}")

    @property
    def clean(self) -> bool:
        """True when the profile changes nothing: the cell skips this module altogether."""
        return (self.sensor.neutral and self.lighting.neutral and self.appearance.neutral
                and self.geometry.neutral)

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly (run.json records it)."""
        return json.loads(json.dumps(dataclasses.asdict(self)))

    def parameters(self) -> dict[str, Any]:
        """Every parameter as ``section.key`` -> value (JSON-friendly; name and description are not
        parameters)."""
        d = self.to_dict()
        out = {k: d[k] for k in ("seed", "calibration_error_mm")}
        for section in _SECTIONS:
            out.update({f"{section}.{k}": v for k, v in d[section].items()})
        return out

    def digest(self) -> str:
        """16 hex of the parameters (the name and description excluded)."""
        d = self.to_dict()
        d.pop("name"), d.pop("description")
        return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]


_SECTIONS = {"sensor": SensorConfig, "lighting": LightingConfig, "appearance": AppearanceConfig,
             "geometry": GeometryConfig}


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

#: units of each parameter, for ``grasp-cell realism --list`` (from the fields' metadata)
UNITS: dict[str, str] = {f.name: f.metadata["unit"] for cls in (RealismProfile, *_SECTIONS.values())
                         for f in fields(cls) if f.metadata}


def active(profile: RealismProfile | None) -> RealismProfile | None:
    """The profile, or None where it changes nothing (the cell then skips realism entirely)."""
    return None if profile is None or profile.clean else profile


def describe(profile: RealismProfile) -> list[str]:
    """Every parameter of ``profile`` as ``section.key = value [unit] (range lo..hi)`` lines."""
    lines = [f"{profile.name}: {profile.description}"]
    for key in ("seed", "calibration_error_mm"):
        lines.append(f"  {key} = {getattr(profile, key)} {UNITS[key]}".rstrip())
    for section in _SECTIONS:
        part = getattr(profile, section)
        for f in fields(part):
            value = getattr(part, f.name)
            shown = "none" if value is None else (list(value) if isinstance(value, tuple) else value)
            (lo, hi), off = f.metadata["bounds"], f.metadata["off"]
            span = f"{lo:g}..{hi:g}" + ("" if off is None else f", or {off:g}: off")
            lines.append(f"  {section}.{f.name} = {shown} [{UNITS[f.name]}] (range {span})")
    return lines


# ---- loading and validation ---------------------------------------------------------------------


def _value(raw: Any, f: dataclasses.Field) -> Any:
    """A TOML value as the field holds it (a list as a tuple); checked by the dataclass."""
    if f.metadata.get("kind") in (_RANGE, _OPT_RANGE) and isinstance(raw, list):
        return tuple(raw)
    return raw


def profile_from_dict(data: dict[str, Any], source: str = "profile", name: str = "custom") -> RealismProfile:
    """A profile from a TOML-like dict (or :meth:`RealismProfile.to_dict`'s); raises ConfigError
    naming the source and the first bad key."""
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: expected a table of realism parameters, got {data!r}")
    top = {"name", "description", "seed", "calibration_error_mm", *_SECTIONS}
    unknown = sorted(set(data) - top)
    if unknown:
        raise ConfigError(f"{source}: unknown key {unknown[0]} (use {', '.join(sorted(top))})")
    kw: dict[str, Any] = {"name": name, **{k: data[k] for k in ("name", "description", "seed",
                                                                "calibration_error_mm") if k in data}}
    try:
        for section, cls in _SECTIONS.items():
            raw = data.get(section, {})
            if not isinstance(raw, dict):
                raise ConfigError(f"[{section}]: expected a table, got {raw!r}")
            known = {f.name: f for f in fields(cls)}
            bad = sorted(set(raw) - set(known))
            if bad:
                raise ConfigError(f"[{section}]: unknown key {bad[0]} (use {', '.join(known)})")
            kw[section] = cls(**{k: _value(v, known[k]) for k, v in raw.items()})
        return RealismProfile(**kw)
    except ConfigError as exc:
        raise ConfigError(f"{source}: {exc}") from None


def first_difference(a: RealismProfile, b: RealismProfile) -> str | None:
    """The first parameter (``section.key``) whose value differs between ``a`` and ``b``, as
    ``key: A -> B``; None when every parameter is the same (names and descriptions aside)."""
    pa, pb = a.parameters(), b.parameters()
    for key in pa:
        if pa[key] != pb[key]:
            return f"{key}: {pa[key]!r} -> {pb[key]!r}"
    return None


def load_profile(spec: str | os.PathLike[str] | RealismProfile | None, option: str = "--realism") -> RealismProfile:
    """A shipped profile by name (``clean``, ``paper``, ``harsh``) or a TOML file's; None: clean.
    ``option``: how the caller's user gave ``spec`` (a flag or an argument), named in errors."""
    if spec is None:
        return PROFILES["clean"]
    if isinstance(spec, RealismProfile):
        return spec
    given = f"{option}{spec!r}" if option.endswith("=") else f"{option} {spec}"  # an argument, or a flag
    if not isinstance(spec, (str, os.PathLike)):
        raise ConfigError(f"{given}: give a profile name ({', '.join(PROFILES)}), a .toml file or a RealismProfile")
    if str(spec) in PROFILES:
        return PROFILES[str(spec)]
    path = Path(spec)
    if path.suffix.lower() != ".toml":
        raise ConfigError(f"{given}: give a profile ({', '.join(PROFILES)}) or a .toml file")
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
