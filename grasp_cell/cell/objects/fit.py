"""Does an object fit the cell? Jaw spans across its footprint, and the checks against the
gripper and the work area, with the limits read from the compiled cell (never copied)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np
from scipy.ndimage import maximum_filter1d, minimum_filter1d

from grasp_cell.cell.objects.solids import ObjectSpec, footprints
from grasp_cell.cell.workcell import CellGeometry, CellNames, check_liftable, compile_cell
from grasp_cell.config import ObjectsConfig, WorkcellConfig
from grasp_cell.errors import ConfigError, MeshError


@dataclass(frozen=True)
class GripperLimits:
    """What an object must fit: the compiled cell's geometry (:class:`CellGeometry`) less the
    margins of :class:`~grasp_cell.config.ObjectsConfig` [m, kg]."""

    geometry: CellGeometry  #: read from the compiled model
    config: ObjectsConfig  #: the margins kept from it

    @property
    def opening_m(self) -> float:
        """Pad faces apart when open."""
        return self.geometry.gripper_opening

    @property
    def span_m(self) -> float:
        """Widest jaw span taken: the opening less the clearance for the pose error."""
        return self.geometry.gripper_opening - self.config.grasp_clearance_m

    @property
    def finger_width_m(self) -> float:
        """Pad width: the strip of the object the jaws close on."""
        return 2.0 * float(self.geometry.pad_half_size[1])

    @property
    def work_area_m(self) -> tuple[float, float]:
        """Site ``work_area``'s size (x, y)."""
        half = self.geometry.work_area_half_extents
        return 2.0 * float(half[0]), 2.0 * float(half[1])

    @property
    def max_height_m(self) -> float:
        """The palm's underside at the grasping height, less the palm margin."""
        return self.geometry.grasp_height + self.geometry.tcp_to_palm_bottom - self.config.palm_margin_m

    @property
    def liftable_mass_kg(self) -> float:
        """2 mu F / g (:attr:`CellGeometry.liftable_mass`)."""
        return self.geometry.liftable_mass


@lru_cache(maxsize=8)
def cell_limits(config: ObjectsConfig = ObjectsConfig(),
                workcell: WorkcellConfig = WorkcellConfig()) -> GripperLimits:
    """The limits of the cell ``workcell`` describes, from its compiled empty scene (cached)."""
    model = compile_cell(None, workcell)
    return GripperLimits(CellGeometry.read(model, CellNames.resolve(model)), config)

def grasp_width(spec: ObjectSpec, finger_width_m: float, n_directions: int = 90) -> tuple[float, float]:
    """Narrowest jaw span [m] over grasps through the centre of mass, and its direction [rad].

    A parallel-jaw grasp closing along direction u with fingers ``finger_width_m`` wide touches
    only the strip of the object within half a finger width of the grasp line; its span is that
    strip's extent along u. The grasp line goes through the centre of mass (the x-y origin),
    where the paper's heuristic grasps, so a plate cannot "fit" by its corner.
    """
    outlines = footprints(spec.pieces)
    half = finger_width_m * 1e3 / 2.0
    reach = float(np.abs(spec.vertices[:, :2]).max()) * 2e3 + 10.0
    best = (math.inf, 0.0)
    for angle in np.linspace(0.0, math.pi, n_directions, endpoint=False):
        u = np.array([math.cos(angle), math.sin(angle)])
        n = np.array([-u[1], u[0]])
        strip = np.array([-reach * u - half * n, reach * u - half * n, reach * u + half * n, -reach * u + half * n],
                         dtype=np.float32)
        lo, hi = math.inf, -math.inf
        for outline in outlines:
            area, inter = cv2.intersectConvexConvex(outline, strip)
            if area <= 0.0 or inter is None:
                continue
            p = inter.reshape(-1, 2).astype(np.float64) @ u
            lo, hi = min(lo, float(p.min())), max(hi, float(p.max()))
        if hi > lo and (hi - lo) * 1e-3 < best[0]:
            best = ((hi - lo) * 1e-3, float(angle))
    return best


def narrowest_grasp(spec: ObjectSpec, finger_width_m: float, max_slope_rad: float = math.pi / 6,
                    n_directions: int = 90, resolution_m: float = 0.0005) -> tuple[float, float]:
    """Narrowest jaw span [m] over every grasping line across the object, and its direction [rad].

    Unlike :func:`grasp_width` the line may pass anywhere (the paper's grasps are off the centre
    of mass; that is what d9 measures), but both pads must bear on the object over their whole
    width: every line of the finger-wide strip crosses the footprint, so a disc cannot "fit" by
    its rim; and the sides they close on must be within ``max_slope_rad`` of square to the
    closing direction, so a box cannot "fit" across its corner. Computed on the footprint
    rasterised at ``resolution_m`` for each direction: per
    row (a line along the closing direction) the extent of the object, then the span of
    ``finger_width_m`` consecutive, all-occupied rows.
    """
    reach = float(np.abs(spec.vertices[:, :2]).max()) * 2.0
    # at most ~800 pixels across: a file in the wrong units can be metres wide
    resolution_m = max(resolution_m, reach / 800.0)
    outlines = [o.astype(np.float64) * 1e-3 / resolution_m for o in footprints(spec.pieces)]  # px
    rows = max(1, round(finger_width_m / resolution_m))
    size = int(math.ceil(reach / resolution_m)) + 4
    best = (math.inf, 0.0)
    for angle in np.linspace(0.0, math.pi, n_directions, endpoint=False):
        # rotate so that the closing direction u becomes the image's x axis (columns)
        c, s = math.cos(angle), math.sin(angle)
        rot = np.array([[c, s], [-s, c]])
        mask = np.zeros((size, size), np.uint8)
        for outline in outlines:
            pts = np.round(outline @ rot.T + size / 2.0).astype(np.int32)
            cv2.fillConvexPoly(mask, pts, 1)
        filled = mask.any(axis=1)
        if filled.sum() < rows:
            continue
        cols = np.arange(size)
        left = np.where(filled, np.where(mask, cols, size).min(axis=1), size)
        right = np.where(filled, np.where(mask, cols, -1).max(axis=1), -1)
        # windows of `rows` consecutive rows, all occupied: span = max(right) - min(left) + 1
        full = minimum_filter1d(filled.astype(np.uint8), rows, mode="constant", cval=0).astype(bool)
        # the sides' slope over the strip: how far the leftmost / rightmost column moves
        steep = max(1.0, math.tan(max_slope_rad) * rows)
        for edge in (left, right):
            e = np.where(filled, edge, 0)
            full &= (maximum_filter1d(e, rows, mode="nearest")
                     - minimum_filter1d(e, rows, mode="nearest")) <= steep
        span = (maximum_filter1d(right, rows, mode="constant", cval=-1)
                - minimum_filter1d(left, rows, mode="constant", cval=size))
        if full.any():
            width = float(span[full].min()) * resolution_m
            if width < best[0]:
                best = (width, float(angle))
    return best


def _footprint_diameter(spec: ObjectSpec) -> float:
    pts = cv2.convexHull((spec.vertices[:, :2] * 1e3).astype(np.float32)).reshape(-1, 2).astype(np.float64)
    d = pts[:, None, :] - pts[None, :, :]
    return float(np.sqrt((d**2).sum(-1)).max()) * 1e-3


def check_fits(spec: ObjectSpec, config: ObjectsConfig, source: str,
               limits: GripperLimits | None = None) -> None:
    """Raise MeshError (naming ``source``) if the object does not fit the gripper or the cell
    (``limits``: those of the default cell when None)."""
    limits = limits or cell_limits(config)
    largest = float(spec.extents.max())
    if largest < config.min_size_m:
        raise MeshError(f"{source}: too small: {largest * 1e3:.1f} mm across < {config.min_size_m * 1e3:.0f} mm "
                        "(wrong units? --scale converts the file's units to metres)")
    fits = limits.span_m
    # only an object no grasping line fits is refused; one that fits somewhere is a valid object
    # on which some grasps fail (the paper grasps off the centre of mass)
    width, _ = narrowest_grasp(spec, limits.finger_width_m, config.max_contact_slope_rad)
    if width > fits:
        raise MeshError(
            f"{source}: too wide for the gripper: no grasping line across it fits; the narrowest spans "
            f"{width * 1e3:.0f} mm > {fits * 1e3:.0f} mm ({limits.opening_m * 1e3:.0f} mm opening less "
            f"{config.grasp_clearance_m * 1e3:.0f} mm clearance; try a smaller --scale"
            # ten times too wide is a unit mistake rather than a big object
            + ("; wrong units? the file is read as metres: --scale 0.001 for mm, 0.0254 for inches)"
               if width > 10 * fits else ")")
        )
    diameter = _footprint_diameter(spec)
    if diameter > min(limits.work_area_m):
        raise MeshError(
            f"{source}: too large for the work area: footprint {diameter * 1e3:.0f} mm across > "
            f"{min(limits.work_area_m) * 1e3:.0f} mm (try a smaller --scale)"
        )
    height = float(spec.extents[2])
    if height > limits.max_height_m:
        raise MeshError(
            f"{source}: too tall: {height * 1e3:.0f} mm resting > {limits.max_height_m * 1e3:.0f} mm"
            " (try a smaller --scale)"
        )


def check_mass(spec: ObjectSpec, limits: GripperLimits | None = None, config: ObjectsConfig | None = None) -> None:
    """Raise ConfigError when ``spec`` is heavier than the pads can hold at all, or lighter than
    air (:attr:`~grasp_cell.config.ObjectsConfig.min_density_kg_m3`)."""
    least = (config or ObjectsConfig()).min_density_kg_m3
    if spec.volume > 0 and spec.mass / spec.volume < least:
        raise ConfigError(f"object {spec.name!r}: mass {spec.mass:g} kg in {spec.volume * 1e6:.3g} cm^3 is "
                          f"{spec.mass / spec.volume:.3g} kg/m^3, lighter than air ({least:g} kg/m^3); give its "
                          "real --mass")
    check_liftable(spec, (limits or cell_limits()).geometry)
