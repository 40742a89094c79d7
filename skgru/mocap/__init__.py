"""Motion-capture geometry: root transforms, skeletons, kinematics, files, drawing.

Channels follow the layout of the MIT walking data: joint ``j`` occupies
columns ``6j .. 6j+5``, an exponential-map rotation relative to its parent and
then its offset in the parent's frame; joint 0 is the root, whose columns hold
either its absolute orientation and position or their ground-invariant form.
The world frame is z up; lengths are in the skeleton's ``units`` (mm for the
MIT data). Files: BVH (:func:`read_bvh`, :func:`write_bvh`) and the Acclaim
ASF/AMC pair of the CMU database (:func:`read_asf`, :func:`read_amc`), both
read into a :class:`Motion`; :func:`read_motion_file` reads any of them, or
the MIT walking ``.mat`` (:func:`read_mit_walking_file`), by its extension, and
:func:`resample` changes the frame rate.
:func:`euler_angle_error` is the motion-prediction papers' error measure and
:func:`rotation_angle_error` one that does not depend on Euler angles;
:func:`npss`, :func:`sample_diversity` and :func:`sample_coverage` measure
generated motion.

Everything here needs only numpy, scipy and scikit-learn (no torch:
importing :mod:`skgru.mocap` does not load the estimators); drawing
(:mod:`skgru.mocap.plotting`) needs the optional matplotlib (``pip install
skgru[plot]``) and imports it only when called. :func:`save_html` writes a
web page that plays motion in 3-D in a browser, and needs nothing more.
"""

from ._root import absolute_to_ground_invariant, ground_invariant_to_absolute
from ._rotations import (
    EULER_ORDERS,
    euler_to_matrix,
    expmap_to_matrix,
    matrix_to_euler,
    matrix_to_expmap,
)
from .amc import read_amc
from .asf import AcclaimSkeleton, read_asf
from .bvh import read_bvh, write_bvh
from .files import MotionFileError, find_asf, read_motion_file, read_motions
from .generation import generate_motion
from .generation_metrics import npss, sample_coverage, sample_diversity
from .html import save_html
from .kinematics import check_channels, forward_kinematics
from .metrics import euler_angle_error, expmap_frames_to_euler, rotation_angle_error
from .mit import read_mit_walking_file
from .model_metadata import motion_from_metadata, motion_metadata
from .motion import Motion
from .plotting import plot_feature_means, plot_filmstrip, save_gif
from .resample import resample
from .skeleton import MIT_JOINT_NAMES, Skeleton

# The comment below is the documentation of the alias (autodoc reads it).
#: Another name for :class:`Motion`, from when only BVH files were read.
BVHMotion = Motion

__all__ = [
    "AcclaimSkeleton",
    "BVHMotion",
    "EULER_ORDERS",
    "MIT_JOINT_NAMES",
    "Motion",
    "MotionFileError",
    "Skeleton",
    "absolute_to_ground_invariant",
    "check_channels",
    "euler_angle_error",
    "euler_to_matrix",
    "expmap_frames_to_euler",
    "expmap_to_matrix",
    "find_asf",
    "forward_kinematics",
    "generate_motion",
    "ground_invariant_to_absolute",
    "matrix_to_euler",
    "matrix_to_expmap",
    "motion_from_metadata",
    "motion_metadata",
    "npss",
    "plot_feature_means",
    "plot_filmstrip",
    "read_amc",
    "read_asf",
    "read_bvh",
    "read_mit_walking_file",
    "read_motion_file",
    "read_motions",
    "resample",
    "rotation_angle_error",
    "sample_coverage",
    "sample_diversity",
    "save_gif",
    "save_html",
    "write_bvh",
]
