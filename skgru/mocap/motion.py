"""Motion read from a file: a skeleton, its channels and how to write them back."""

from dataclasses import dataclass, field

import numpy as np

from ._bvh_writer import write_bvh
from .kinematics import forward_kinematics
from .skeleton import Skeleton

__all__ = ["Motion", "BVHMotion"]


@dataclass
class Motion:
    """Motion in the package layout, as the file readers return it.

    :func:`~skgru.mocap.read_bvh` and :func:`~skgru.mocap.read_amc` both
    return this type, so the rest of the package (forward kinematics,
    :meth:`write`, :func:`~skgru.mocap.resample`,
    :class:`~skgru.preprocessing.MocapNormalizer`) treats motion from any
    file the same way.

    Parameters
    ----------
    skeleton : Skeleton
        Joints in the file's order; offsets in the package frame (z up), in
        ``skeleton.units``.
    channels : ndarray of shape (n_frames, 6 * n_joints)
        The motion in the package layout with an absolute root (not
        ground-invariant): per joint an exponential-map rotation and its
        offset (the file's translations where it has them).
    frame_time : float
        Seconds per frame.
    channel_specs : tuple of tuple of str
        Each joint's channels as BVH names, in the order the file gives them
        (e.g. ``("Xposition", "Yposition", "Zposition", "Zrotation",
        "Xrotation", "Yrotation")``); they give the Euler orders that
        :meth:`write` uses.
    end_sites : dict of int to ndarray of shape (3,), default={}
        ``End Site`` offsets (package frame) by the index of their joint.
    up_axis : str, default="y"
        The file's up axis that was assumed when reading; :meth:`write` uses
        it again.

    Attributes
    ----------
    frame_rate : float
        Frames per second, ``1 / frame_time``.
    n_frames : int
        Number of frames.
    units : str or None
        The length unit, ``skeleton.units``.
    rotation_orders : tuple of str
        Each joint's Euler order, for writing back.

    See Also
    --------
    read_bvh, read_amc : The readers.
    resample : The same motion at another frame rate.

    Notes
    -----
    Unpacking gives the three essentials:
    ``skeleton, channels, frame_time = read_bvh(path)``. ``BVHMotion`` is
    another name for this class.

    Examples
    --------
    >>> import numpy as np
    >>> from skgru.mocap import Motion, Skeleton
    >>> skel = Skeleton(["hips", "knee"], [-1, 0], [[0, 0, 0], [0, 0, -400]], units="mm")
    >>> channels = skel.rest_channels(3)
    >>> channels[:, 5] = 900.0
    >>> motion = Motion(skel, channels, 1 / 30, (("Xposition",), ("Xrotation",)))
    >>> motion.n_frames, motion.frame_rate, motion.units
    (3, 30.0, 'mm')
    >>> motion.positions()[0]
    array([[  0.,   0., 900.],
           [  0.,   0., 500.]])
    """

    skeleton: Skeleton
    channels: np.ndarray
    frame_time: float
    channel_specs: tuple
    end_sites: dict = field(default_factory=dict)
    up_axis: str = "y"

    def __iter__(self):
        # allows ``skeleton, channels, frame_time = read_bvh(path)``
        return iter((self.skeleton, self.channels, self.frame_time))

    @property
    def frame_rate(self):
        """Frames per second, ``1 / frame_time``."""
        return 1.0 / self.frame_time

    @property
    def n_frames(self):
        """Number of frames."""
        return self.channels.shape[0]

    @property
    def units(self):
        """The length unit of the skeleton and the positions, or None."""
        return self.skeleton.units

    @property
    def rotation_orders(self):
        """Each joint's Euler order, as a 3-letter string such as ``"ZXY"``.

        A joint with fewer than three rotation channels gets its axes first
        and the missing ones after, in x, y, z order (so writing it back with
        this order keeps its rotation exactly).
        """
        orders = []
        for spec in self.channel_specs:
            axes = "".join(name[0].upper() for name in spec if name.lower().endswith("rotation"))
            axes += "".join(a for a in "XYZ" if a not in axes)
            orders.append(axes)
        return tuple(orders)

    def positions(self):
        """World positions of the joints, shape (n_frames, n_joints, 3).

        Returns
        -------
        positions : ndarray of shape (n_frames, n_joints, 3)
            z up, in :attr:`units`.
        """
        return forward_kinematics(self.skeleton, self.channels, ground_invariant=False)

    def write(self, path, **kwargs):
        """Write the motion as BVH with its own orders and frame rate.

        Parameters
        ----------
        path : str or os.PathLike
            Destination ``.bvh`` file.
        **kwargs
            Keyword arguments of :func:`~skgru.mocap.write_bvh`; they override
            the defaults taken from this motion (``order``, ``up_axis``,
            ``end_sites``).
        """
        options = dict(order=self.rotation_orders, up_axis=self.up_axis, end_sites=self.end_sites)
        options.update(kwargs)
        write_bvh(
            path, self.skeleton, self.channels, self.frame_rate, ground_invariant=False, **options
        )


# The name this type had when only BVH files were read.
BVHMotion = Motion
