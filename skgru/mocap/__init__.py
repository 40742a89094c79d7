"""Motion-capture geometry: root transforms, skeletons, kinematics, BVH, drawing.

Channels follow the layout of the MIT walking data: joint ``j`` occupies
columns ``6j .. 6j+5``, an exponential-map rotation relative to its parent and
then its offset in the parent's frame; joint 0 is the root, whose columns hold
either its absolute orientation and position or their ground-invariant form.
The world frame is z up, in mm.

Everything here is plain numpy; drawing (:mod:`skgru.mocap.plotting`) needs the
optional matplotlib (``pip install skgru[plot]``) and imports it only when
called.
"""

from ._root import absolute_to_ground_invariant, ground_invariant_to_absolute
from ._rotations import (
    EULER_ORDERS,
    euler_to_matrix,
    expmap_to_matrix,
    matrix_to_euler,
    matrix_to_expmap,
)
from .bvh import BVHMotion, read_bvh, write_bvh
from .kinematics import check_channels, forward_kinematics
from .plotting import plot_feature_means, plot_filmstrip, render_mit_examples, save_gif
from .skeleton import MIT_JOINT_NAMES, Skeleton

__all__ = [
    "BVHMotion",
    "EULER_ORDERS",
    "MIT_JOINT_NAMES",
    "Skeleton",
    "absolute_to_ground_invariant",
    "check_channels",
    "euler_to_matrix",
    "expmap_to_matrix",
    "forward_kinematics",
    "ground_invariant_to_absolute",
    "matrix_to_euler",
    "matrix_to_expmap",
    "plot_feature_means",
    "plot_filmstrip",
    "read_bvh",
    "render_mit_examples",
    "save_gif",
    "write_bvh",
]
