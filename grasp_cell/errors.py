"""The project's error hierarchy.

Every error a user can cause (bad path, bad mass, unreachable pose, no object in the image…) is a
:class:`GraspCellError` whose message is one line naming the file, field or value at fault. The
CLI prints that line and exits with status 2; nothing else reaches the user as a traceback.
"""


class GraspCellError(Exception):
    """Base class: a problem the user can fix, reported as one line."""


class ConfigError(GraspCellError):
    """A configuration value or command-line argument is invalid."""


class SceneError(GraspCellError):
    """The MJCF scene could not be loaded or composed."""


class MeshError(GraspCellError):
    """An object mesh is unreadable, not a solid, or does not fit the cell."""


class UnreachableError(GraspCellError):
    """A commanded pose is outside the arm's workspace or joint limits."""


class VisionError(GraspCellError):
    """The image cannot be analysed (no object, object touches the border, …)."""


class NoObjectError(VisionError):
    """No object was found in the image."""


class BorderError(VisionError):
    """The object touches the image border, so its silhouette is incomplete."""


class CalibrationError(GraspCellError):
    """The image-to-robot calibration is missing, stale or degenerate."""


class MemoryFileError(GraspCellError):
    """A stored-grasp memory file is corrupt or of an incompatible version."""


class MissingExtraError(GraspCellError, ImportError):
    """An optional extra (``pip install -e ".[env]"``) is needed for this part of the package."""
