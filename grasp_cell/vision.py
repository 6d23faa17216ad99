"""Vision: pure functions on grey uint8 images (paper sections 3.2.1 and 3.3, Figure 5).

:func:`analyse` segments the object (fixed threshold, patches < 50 px removed, holes filled,
morphological smoothing), finds its centre of mass and axis of least second moment (Horn, *Robot
Vision*, p. 53), resolves the direction of the X axis (-X toward the nearer edge, ``h1``) and marks
its boundary as a closed, ordered, thinned curve in which every pixel has exactly two 8-neighbours.

The two primitives of section 3.3 work on the returned :class:`Silhouette` and are cheap (tens of
microseconds) because :func:`analyse` precomputes a pixel -> boundary-index map and the internal
normal of every boundary point:

* :func:`ray_to_boundary`: from a point inside the object, go in a direction until the boundary;
* :func:`internal_normal` / :func:`normal_angle`: the internal normal at a boundary point, from two
  neighbouring boundary points, or ``None`` where the curvature is too high.

Coordinates: points are (x, y) = (column, row), row 0 at the top; arrays are indexed [row, col].
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np
from numpy.typing import ArrayLike

from grasp_cell.config import VisionConfig
from grasp_cell.errors import BorderError, NoObjectError, VisionError

__all__ = [
    "Silhouette",
    "analyse",
    "segment",
    "boundary_normals",
    "ray_to_boundary",
    "internal_normal",
    "normal_angle",
    "to_grey",
    "draw_overlay",
]

_DEFAULT = VisionConfig()


@dataclass(frozen=True, eq=False)
class Silhouette:
    """The analysed object of one top image (all lengths in pixels)."""

    mask: np.ndarray  #: (H, W) bool, the smoothed, hole-filled object
    area_px: int  #: number of object pixels
    center: np.ndarray  #: (2,) float (x, y), mean of the object pixel coordinates
    axis: np.ndarray  #: (2,) unit (x, y) of +X (main axis); -X points to the nearer edge (h1)
    axis_angle: float  #: rad in [0, pi), main axis from +x (columns) toward +y (rows)
    h1: float  #: px, centre to edge along -X (the shorter side)
    h2: float  #: px, centre to edge along +X
    boundary: np.ndarray  #: (N, 2) int (x, y), closed, thinned, ordered, interior on the left
    n_objects: int = 1  #: objects left after cleaning; the largest was taken when > 1
    bbox: tuple[int, int, int, int] = (0, 0, 0, 0)  #: (x0, y0, x1, y1) inclusive bounds of the boundary
    # normals, index_map: always set by silhouette(); the None default is for silhouettes built by hand
    normals: np.ndarray = field(repr=False, default=None)  # type: ignore[arg-type]  #: (N, 2) unit internal normals, NaN = undefined
    index_map: np.ndarray = field(repr=False, default=None)  # type: ignore[arg-type]  #: (H, W) int32 boundary index, -1 elsewhere
    config: VisionConfig = _DEFAULT

    @property
    def minor_axis(self) -> np.ndarray:
        """(2,) unit (x, y) of +Y of the object frame: +X turned by +90 deg in image coordinates."""
        return np.array([-self.axis[1], self.axis[0]])


def to_grey(image: np.ndarray) -> np.ndarray:
    """Return a grey uint8 image from a grey, RGB or RGBA uint8 array (RGB order assumed)."""
    image = np.asarray(image)
    if image.dtype != np.uint8:
        raise VisionError(f"image dtype {image.dtype}: expected uint8")
    if image.ndim == 2:
        return image
    if image.ndim == 3 and image.shape[2] == 3:
        return cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)
    if image.ndim == 3 and image.shape[2] == 4:
        return cv2.cvtColor(image, cv2.COLOR_RGBA2GRAY)
    raise VisionError(f"image shape {image.shape}: expected (H, W), (H, W, 3) or (H, W, 4)")


def _remove_small(mask: np.ndarray, min_px: int) -> tuple[np.ndarray, np.ndarray]:
    """Drop 8-connected patches smaller than ``min_px``; return (labels, areas of kept labels)."""
    # the labels alone, and their areas by counting: OpenCV's statistics cost 5x the labelling
    n, labels = cv2.connectedComponents(mask, connectivity=8)
    if n <= 2:  # one patch at most (the usual case): its area is the count of set pixels
        areas = np.zeros(n, np.int64)
        areas[1:] = cv2.countNonZero(mask)
    else:
        areas = np.bincount(labels.ravel(), minlength=n)
    areas[0] = 0  # label 0 is the background
    keep = areas >= min_px
    keep[0] = False
    return labels, np.where(keep, areas, 0)


def _fill_holes(mask: np.ndarray) -> np.ndarray:
    """Fill every background region enclosed by the object (uint8 0/1 in, uint8 0/1 out)."""
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    filled = np.zeros_like(mask)
    cv2.drawContours(filled, contours, -1, 1, thickness=cv2.FILLED)
    return filled


def segment(image: np.ndarray, config: VisionConfig = _DEFAULT) -> tuple[np.ndarray, int]:
    """Segment the object: threshold, remove small patches, fill holes, smooth, keep the largest.

    Returns ``(mask, n_objects)``: the (H, W) uint8 0/1 mask of the largest object and the number
    of objects that remained after cleaning. Raises :class:`NoObjectError` if none remains.
    """
    grey = to_grey(image)
    box, (x0, y0), n_objects = _segment_box(grey, config)
    full = np.zeros_like(grey)
    full[y0:y0 + box.shape[0], x0:x0 + box.shape[1]] = box
    return full, n_objects


def _segment_box(grey: np.ndarray, config: VisionConfig) -> tuple[np.ndarray, tuple[int, int], int]:
    """:func:`segment` on the bounding box of the bright pixels, padded by more than the kernel
    (so the morphology gives what it would on the whole image; objects cover a small part of the
    frame): ``(mask of the box, (x0, y0) of the box, n_objects)``; every pixel outside is 0."""
    _, binary = cv2.threshold(grey, config.threshold, 1, cv2.THRESH_BINARY)
    x, y, w, h = cv2.boundingRect(binary)
    if w == 0:
        raise NoObjectError(f"no pixel brighter than threshold {config.threshold}")
    pad = max(config.smooth_kernel_px, 1) + 2
    y0, x0 = max(y - pad, 0), max(x - pad, 0)
    y1, x1 = min(y + h + pad, binary.shape[0]), min(x + w + pad, binary.shape[1])
    mask, n_objects = _segment_binary(np.ascontiguousarray(binary[y0:y1, x0:x1]), config)
    return mask, (x0, y0), n_objects


def _segment_binary(binary: np.ndarray, config: VisionConfig) -> tuple[np.ndarray, int]:
    """:func:`segment` after thresholding, on a uint8 0/1 array."""
    labels, areas = _remove_small(binary, config.min_patch_px)
    if not areas.any():
        raise NoObjectError(f"no object brighter than threshold {config.threshold} "
                            f"with at least {config.min_patch_px} px")
    # every patch kept (the usual case): the mask is the binary image itself
    mask = binary if np.all(areas[1:] > 0) else (areas[labels] > 0).astype(np.uint8)
    mask = _fill_holes(mask)
    if config.smooth_kernel_px > 1:
        # Opening removes spurs and thin bridges, closing fills notches and slits: both are the
        # paper's "local considerations", and they keep the boundary free of 1-2 px wide parts.
        k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (config.smooth_kernel_px,) * 2)
        mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, k)
        mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, k)
    labels, areas = _remove_small(mask, config.min_patch_px)
    n_objects = int(np.count_nonzero(areas))
    if n_objects == 0:
        raise NoObjectError(f"no object left after smoothing (kernel {config.smooth_kernel_px} px)")
    if len(areas) > 2:  # else one patch, all of the mask: it stays as it is
        mask = (labels == int(np.argmax(areas))).astype(np.uint8)
    return _fill_holes(mask), n_objects


def _outer_contour(mask: np.ndarray) -> np.ndarray:
    """The largest external 8-connected contour of a uint8 mask as (N, 2) int (x, y)."""
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        raise NoObjectError("no object left while thinning its boundary")
    c = max(contours, key=len)
    return c[:, 0, :].astype(np.int64)


def _roll(a: np.ndarray, shift: int) -> np.ndarray:
    """``np.roll(a, shift, axis=0)`` (a new array), without its generic set-up."""
    s = shift % len(a) if len(a) else 0
    return np.concatenate((a[-s:], a[:-s])) if s else a.copy()


def _drop_redundant(pts: np.ndarray) -> np.ndarray:
    """Remove pixels not needed for 8-connectivity of the closed curve, and repeated pixels.

    A pixel whose predecessor and successor are already 8-neighbours is redundant (corners of
    staircases, tips of one-pixel spurs where the contour turns back). Runs of redundant pixels
    are removed one at a time from their start so the curve never disconnects.
    """
    while len(pts) > 3:
        same = np.all(pts == _roll(pts, -1), axis=1)
        if same.any():
            pts = pts[~same]
            continue
        prev, nxt = _roll(pts, 1), _roll(pts, -1)
        redundant = np.max(np.abs(nxt - prev), axis=1) <= 1
        if not redundant.any():
            break
        first_of_run = redundant & ~_roll(redundant, 1)
        if not first_of_run.any():  # every pixel redundant: a tiny blob
            first_of_run = np.zeros_like(redundant)
            first_of_run[0] = True
        pts = pts[~first_of_run]
    return pts


def _violations(pts: np.ndarray, shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """Boundary pixels that break "exactly two neighbours, visited once"; and the index map."""
    index_map = np.full(shape, -1, dtype=np.int32)
    xs, ys = pts[:, 0], pts[:, 1]
    index_map[ys, xs] = np.arange(len(pts), dtype=np.int32)
    repeated = index_map[ys, xs] != np.arange(len(pts))
    on = (index_map >= 0).astype(np.uint8)
    # the set pixels of each 3 x 3 neighbourhood, the pixel included (integer sums)
    counts = cv2.boxFilter(on, cv2.CV_16S, (3, 3), normalize=False, borderType=cv2.BORDER_CONSTANT)
    bad = repeated | (counts[ys, xs] - 1 != 2)
    return bad, index_map


def _thin_boundary(mask: np.ndarray, config: VisionConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Closed thinned boundary of ``mask``; thin parts it cannot thin are cut from the mask.

    Returns ``(boundary, index_map, mask)``. Where two stretches of the curve touch (a neck or a
    strip 1-3 px wide) no thinning can give every pixel two neighbours, so the offending pixels are
    removed from the object and the construction repeated: the thin part is cut off, as the
    paper's smoothing would do with a larger kernel.
    """
    for _ in range(config.max_repair_rounds):
        pts = _drop_redundant(_outer_contour(mask))
        if len(pts) >= 4:
            bad, index_map = _violations(pts, mask.shape)
            if not bad.any():
                return pts, index_map, mask
            mask = mask.copy()
            mask[pts[bad, 1], pts[bad, 0]] = 0
        else:
            mask = np.zeros_like(mask)
        labels, areas = _remove_small(mask, 1)
        if not areas.any():
            raise NoObjectError("object too thin: nothing left after thinning its boundary")
        mask = _fill_holes((labels == int(np.argmax(areas))).astype(np.uint8))
    raise VisionError(f"boundary could not be thinned in {config.max_repair_rounds} rounds "
                      "(max_repair_rounds)")


def _orient(pts: np.ndarray) -> np.ndarray:
    """Order the curve so the interior is on the left of the walking direction in (x, y)."""
    x, y = pts[:, 0].astype(float), pts[:, 1].astype(float)
    signed = np.sum(x * _roll(y, -1) - _roll(x, -1) * y)
    # Positive shoelace sum in (x, y) = counter-clockwise in that frame = interior to the left.
    return pts if signed > 0 else pts[::-1].copy()


def boundary_normals(boundary: np.ndarray, k: int, max_turn: float) -> np.ndarray:
    """(N, 2) unit internal normals of a closed curve oriented interior-on-the-left; NaN = undefined.

    At point i the neighbours are a = p[i-k] and b = p[i+k]. The normal is the tangent b - a
    turned +90 deg (toward the interior). It is undefined where the half-chords p[i]-a and b-p[i]
    turn by more than ``max_turn`` [rad] (curvature too high: corners, tight bends).
    """
    p = boundary.astype(float)
    a, b = _roll(p, k), _roll(p, -k)
    u, v = p - a, b - p
    cross = u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
    dot = np.sum(u * v, axis=1)
    turn = np.abs(np.arctan2(cross, dot))
    t = b - a
    n = np.stack([-t[:, 1], t[:, 0]], axis=1)
    length = np.hypot(n[:, 0], n[:, 1])
    with np.errstate(invalid="ignore", divide="ignore"):
        n = n / length[:, None]
    n[(turn > max_turn) | (length == 0)] = np.nan
    return n


def _axis_extent(mask: np.ndarray, center: np.ndarray, direction: np.ndarray) -> float:
    """Distance [px] from ``center`` to the object's farthest edge along ``direction``.

    The edge is taken half a pixel beyond the centre of the last object pixel on the ray, so an
    ideal digitised ellipse gives its semi-axis. Concave objects whose axis leaves and re-enters
    the object count the far part too (the centre may even lie outside the object).
    """
    t, rows, cols = _ray_pixels(center, direction, mask.shape)
    inside = mask[rows, cols] > 0
    if not inside.any():
        return 0.0
    j = len(inside) - 1 - int(np.argmax(inside[::-1]))
    pc = np.array([cols[j], rows[j]], dtype=float)
    return float(np.dot(pc - center, direction) + 0.5)


def analyse(image: np.ndarray, config: VisionConfig = _DEFAULT) -> Silhouette:
    """Segment the object of a grey (or colour) uint8 top image and measure it.

    Raises :class:`NoObjectError` when no object is found, :class:`BorderError` when it touches
    the image border (its silhouette would be incomplete).
    """
    grey = to_grey(image)
    h, w = grey.shape
    box, (bx0, by0), n_objects = _segment_box(grey, config)
    bh, bw = box.shape
    # the object touches the image border where the box does and has object pixels there
    if ((by0 == 0 and box[0].any()) or (by0 + bh == h and box[-1].any())
            or (bx0 == 0 and box[:, 0].any()) or (bx0 + bw == w and box[:, -1].any())):
        raise BorderError(f"the object touches the image border ({w}x{h} image)")
    # Boundary and moments on the object's padded bounding box, then shifted back to the image.
    x, y, ow, oh = cv2.boundingRect(box)
    x, y = x + bx0, y + by0
    x0, y0 = x - 2, y - 2  # the border check guarantees x, y >= 1; 2 px keeps the contour off the edge
    x0, y0 = max(x0, 0), max(y0, 0)
    # within the box: it reaches more than 2 px past the object's pixels, or the image's edge
    sub = np.ascontiguousarray(box[y0 - by0:y + oh + 2 - by0, x0 - bx0:x + ow + 2 - bx0])
    boundary, _, sub = _thin_boundary(sub, config)
    boundary = _orient(boundary)
    m = cv2.moments(sub, binaryImage=True)
    boundary = boundary + np.array([x0, y0])
    mask = np.zeros((h, w), bool)
    mask[y0:y0 + sub.shape[0], x0:x0 + sub.shape[1]] = sub
    index_map = np.full(mask.shape, -1, dtype=np.int32)
    index_map[boundary[:, 1], boundary[:, 0]] = np.arange(len(boundary), dtype=np.int32)

    area = int(round(m["m00"]))
    center = np.array([m["m10"] / m["m00"] + x0, m["m01"] / m["m00"] + y0])
    # Horn p. 53: tan(2 theta) = 2 b / (a - c) with a, b, c the central second moments.
    theta = 0.5 * math.atan2(2.0 * m["mu11"], m["mu20"] - m["mu02"]) % math.pi
    d = np.array([math.cos(theta), math.sin(theta)])
    ext_pos, ext_neg = _axis_extent(mask, center, d), _axis_extent(mask, center, -d)
    if ext_neg <= ext_pos:
        axis, h1, h2 = d, ext_neg, ext_pos
    else:
        axis, h1, h2 = -d, ext_pos, ext_neg

    normals = boundary_normals(boundary, config.normal_neighbour_px, config.max_turn_angle)
    return Silhouette(
        mask=mask, area_px=area, center=center, axis=axis, axis_angle=theta,
        h1=h1, h2=h2, boundary=boundary, n_objects=n_objects, normals=normals,
        bbox=(int(boundary[:, 0].min()), int(boundary[:, 1].min()),
              int(boundary[:, 0].max()), int(boundary[:, 1].max())),
        index_map=index_map, config=config,
    )


def _ray_pixels(start: np.ndarray, direction: np.ndarray, shape: tuple[int, int],
                box: tuple[int, int, int, int] | None = None
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every pixel the ray crosses, in order, until it leaves the image (exact grid traversal).

    ``box`` = (x0, y0, x1, y1), inclusive pixel bounds, stops the ray earlier (default: the image).

    Returns ``(t, rows, cols)`` with t the distance along the unit direction to each pixel's
    midpoint on the ray. The sequence is 4-connected, so it cannot slip through an 8-connected curve.
    """
    h, w = shape
    bx0, by0, bx1, by1 = box if box is not None else (0, 0, w - 1, h - 1)
    x0, y0 = float(start[0]), float(start[1])
    dx, dy = float(direction[0]), float(direction[1])
    # Distance to leaving the rectangle [bx0-0.5, bx1+0.5] x [by0-0.5, by1+0.5].
    tmax = math.inf
    if dx > 0:
        tmax = min(tmax, (bx1 + 0.5 - x0) / dx)
    elif dx < 0:
        tmax = min(tmax, (bx0 - 0.5 - x0) / dx)
    if dy > 0:
        tmax = min(tmax, (by1 + 0.5 - y0) / dy)
    elif dy < 0:
        tmax = min(tmax, (by0 - 0.5 - y0) / dy)
    tmax = max(tmax, 0.0)
    cuts = [np.zeros(1), np.array([tmax])]
    for p0, dp in ((x0, dx), (y0, dy)):
        if abs(dp) > 1e-12:
            lo, hi = sorted((p0, p0 + dp * tmax))
            edges = np.arange(math.ceil(lo - 0.5), math.floor(hi - 0.5) + 1) + 0.5
            cuts.append((edges - p0) / dp)
    t = np.concatenate(cuts)
    t.sort()  # np.unique's sort and de-duplication, without its set-up (no NaN can occur here)
    t = t[np.concatenate(([True], t[1:] != t[:-1]))]
    tm = 0.5 * (t[:-1] + t[1:]) if len(t) > 1 else t
    cols = np.minimum(np.maximum(np.floor(x0 + dx * tm + 0.5).astype(np.intp), 0), w - 1)  # np.clip, less set-up
    rows = np.minimum(np.maximum(np.floor(y0 + dy * tm + 0.5).astype(np.intp), 0), h - 1)
    return tm, rows, cols


def ray_to_boundary(sil: Silhouette, start_xy: ArrayLike, direction_xy: ArrayLike) -> int | None:
    """Index into ``sil.boundary`` of the first boundary point reached from ``start_xy``.

    ``start_xy`` must lie in the object (interior or on the boundary); starting on the boundary,
    the boundary pixels at the start are skipped, so from p1 along the internal normal this finds
    the opposite side. Returns ``None`` if the start is outside the object, or the ray leaves the
    object (or starts on the boundary heading outward) without reaching another boundary point.
    """
    d = np.asarray(direction_xy, dtype=float)
    norm = math.hypot(d[0], d[1])
    if norm == 0.0:
        raise ValueError("ray direction is zero")
    s = np.asarray(start_xy, dtype=float)
    bx0, by0, bx1, by1 = sil.bbox
    if not (bx0 - 0.5 <= s[0] < bx1 + 0.5 and by0 - 0.5 <= s[1] < by1 + 0.5):
        return None  # outside the object's bounding box, so outside the object
    _, rows, cols = _ray_pixels(s, d / norm, sil.mask.shape, sil.bbox)
    idx = sil.index_map[rows, cols]
    on_b = idx >= 0
    j = 0
    if on_b[0]:
        off = np.flatnonzero(~on_b)
        if len(off) == 0:
            return None
        j = int(off[0])
    if not sil.mask[rows[j], cols[j]]:
        return None
    stop = np.flatnonzero(on_b[j:] | ~sil.mask[rows[j:], cols[j:]])
    if len(stop) == 0:
        return None
    k = j + int(stop[0])
    return int(idx[k]) if on_b[k] else None


def internal_normal(sil: Silhouette, index: int) -> np.ndarray | None:
    """Unit (x, y) internal normal at boundary point ``index``; ``None`` where curvature is too high."""
    n = sil.normals[int(index) % len(sil.boundary)]
    if math.isnan(n[0]):
        return None
    return n.copy()


def normal_angle(sil: Silhouette, index: int) -> float | None:
    """Orientation [rad, (-pi, pi]] of the internal normal at ``index`` from +x toward +y; or None."""
    n = sil.normals[int(index) % len(sil.boundary)]
    if math.isnan(n[0]):
        return None
    return math.atan2(n[1], n[0])


def draw_overlay(image: np.ndarray, sil: Silhouette) -> np.ndarray:
    """BGR uint8 image with the boundary (green), centre (red), main axis (blue, +X arrow) drawn."""
    grey = to_grey(image)
    out = cv2.cvtColor(grey, cv2.COLOR_GRAY2BGR)
    out[sil.boundary[:, 1], sil.boundary[:, 0]] = (0, 255, 0)
    c = sil.center
    p_neg = c - sil.axis * sil.h1
    p_pos = c + sil.axis * sil.h2
    as_pt = lambda p: (int(round(p[0])), int(round(p[1])))  # noqa: E731
    cv2.line(out, as_pt(p_neg), as_pt(c), (255, 0, 0), 1, cv2.LINE_AA)
    cv2.arrowedLine(out, as_pt(c), as_pt(p_pos), (255, 0, 0), 1, cv2.LINE_AA, tipLength=0.08)
    cv2.circle(out, as_pt(c), 3, (0, 0, 255), thickness=cv2.FILLED)
    return out
