"""``grasp-cell vision IMAGE.png [--json] [--overlay OUT.png]``: analyse any image's object."""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import sys
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np

from grasp_cell.cli._args import check_output_file, make_parent
from grasp_cell.errors import VisionError


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``vision`` command."""
    p = subparsers.add_parser(
        "vision", help="segment an image's object: centre, main axis, boundary (paper Figure 5)",
        description="Segment the bright object of an image (colour is converted to grey) and "
                    "report its area, centre of mass, main axis, h1/h2 and boundary length.")
    p.add_argument("image", type=Path, help="image file (PNG, or anything OpenCV reads)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    p.add_argument("--overlay", type=Path, metavar="OUT.png",
                   help="write the image with boundary, centre of mass and axis drawn")
    p.set_defaults(func=run)


@contextlib.contextmanager
def _quiet_stderr() -> Iterator[None]:
    """Silence file descriptor 2: OpenCV, libpng and libjpeg print their complaints there
    ("libpng error: Read Error"), and the one-line error that follows says it all."""
    sys.stderr.flush()
    saved, null = os.dup(2), os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(null)


def _check_decodes(path: Path) -> None:
    """Raise VisionError if Pillow knows the format but cannot decode the whole image.

    OpenCV reads a truncated JPEG as a half-grey image and prints libjpeg's warning on stderr;
    Pillow raises. A format Pillow does not know is left to OpenCV.
    """
    from PIL import Image, UnidentifiedImageError  # noqa: PLC0415

    try:
        with Image.open(path) as image:
            image.verify()  # the file's structure: chunks, checksums, its end (libpng wants it)
        with Image.open(path) as image:
            image.load()  # the pixels
    except UnidentifiedImageError:
        return
    except (OSError, SyntaxError, ValueError, Image.DecompressionBombError) as exc:
        why = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise VisionError(f"{path}: corrupt or truncated image ({why})") from None


def _read_grey(path: Path) -> np.ndarray:
    if not path.is_file():
        raise VisionError(f"{path}: no such image file")
    _check_decodes(path)
    with _quiet_stderr():
        grey = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if grey is None:
        raise VisionError(f"{path}: not a readable image")
    return grey


def run(args: argparse.Namespace) -> int:
    """Handler of ``grasp-cell vision``."""
    from grasp_cell import vision  # noqa: PLC0415 (keep --help fast)

    if args.overlay is not None:
        check_output_file(args.overlay, "--overlay")
        if not cv2.haveImageWriter(str(args.overlay)):
            # cv2.imwrite raises (not returns False) on an extension it cannot write
            raise VisionError(f"--overlay {args.overlay}: not an image file name OpenCV can write (use .png)")
    grey = _read_grey(args.image)
    try:
        sil = vision.analyse(grey)
    except VisionError as exc:  # vision's functions see arrays; the user needs the file's name
        raise type(exc)(f"{args.image}: {exc}") from None
    defined = int(np.count_nonzero(~np.isnan(sil.normals[:, 0])))
    result = {
        "image": str(args.image),
        "width_px": int(grey.shape[1]),
        "height_px": int(grey.shape[0]),
        "area_px": sil.area_px,
        "center_px": [round(float(sil.center[0]), 3), round(float(sil.center[1]), 3)],
        "axis_angle_deg": round(math.degrees(sil.axis_angle), 3),
        "x_axis": [round(float(sil.axis[0]), 6), round(float(sil.axis[1]), 6)],
        "h1_px": round(sil.h1, 3),
        "h2_px": round(sil.h2, 3),
        "boundary_px": int(len(sil.boundary)),
        "normals_defined": defined,
        "n_objects": sil.n_objects,
    }
    if args.overlay is not None:
        out = vision.draw_overlay(grey, sil)
        make_parent(args.overlay, "--overlay")  # as render --out does
        if not cv2.imwrite(str(args.overlay), out):
            raise VisionError(f"{args.overlay}: cannot write the overlay image")
        result["overlay"] = str(args.overlay)
    if args.json:
        print(json.dumps(result))
    else:
        for key, value in result.items():
            print(f"{key:16s} {value}")
        if sil.n_objects > 1:
            print(f"note: {sil.n_objects} objects found; the largest was analysed")
    return 0
