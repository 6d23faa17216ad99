"""The one typed configuration of grasp_cell.

Frozen dataclasses, one section per subsystem, SI units inside (m, kg, rad, s, N); the paper's
degrees, millimetres and percentages appear only where tables are written. Physical constants of
the cell itself (masses, friction, solref, camera poses, gripper force) are owned by the MJCF in
``scenes/`` and ``assets/``; the sections here hold the software's parameters and, where Python
needs a physical value, they say which MJCF element it is read from at run time.

Change a value with :func:`dataclasses.replace` on a section, e.g.
``replace(DEFAULT.vision, threshold=80)``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

#: Repository root when run from a checkout, else the installed package's parent.
PACKAGE_DIR = Path(__file__).resolve().parent
ROOT_DIR = PACKAGE_DIR.parent
SCENES_DIR = PACKAGE_DIR / "data" / "scenes" if (PACKAGE_DIR / "data").exists() else ROOT_DIR / "scenes"
ASSETS_DIR = PACKAGE_DIR / "data" / "assets" if (PACKAGE_DIR / "data").exists() else ROOT_DIR / "assets"

# ---- section: workcell / action (issue 2) -------------------------------------------------------

# ---- section: objects (issues 2, 5) -------------------------------------------------------------

# ---- section: vision / calibration / grading (issue 3) ------------------------------------------

# ---- section: section 2 study: cones, strategies, mechanical model (issue 4) --------------------

# ---- section: control / trial (issue 5) ---------------------------------------------------------

# ---- section: learning / experiments (issue 6) --------------------------------------------------
