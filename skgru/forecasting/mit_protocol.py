"""The MIT walking benchmark protocol: which frames train, validate and test.

Train on sequences 1 and 2 and frames [0, 2502) of sequence 3, test on frames
[2502, 3128) of sequence 3. Every error is a per-feature mean squared error
in z-units: the 49 varying channels z-scored over all 3,826 frames (Taylor's
convention). Hyper-parameters are chosen on a validation tail of the training
part, frames [2002, 2502) of sequence 3, never on the test part.
"""

from dataclasses import dataclass, replace

import numpy as np

from ..preprocessing import MocapNormalizer

#: Frames of sequence 3 that belong to the training part.
TRAIN_END = 2502
#: The validation tail cut from the training part, for model selection.
VALIDATION_FRAMES = 500
#: The feature whose rhythm gives the gait period: the left knee's flexion.
GAIT_CHANNEL = "lknee_ry"


@dataclass
class ProtocolData:
    """The protocol's split of the MIT walking data.

    Parameters
    ----------
    raw_train : list of ndarray of shape (n_frames_i, 108)
        The training part, raw channels.
    raw_test : ndarray of shape (626, 108)
        The test part, raw channels.
    protocol : MocapNormalizer
        The z-scoring over all frames that defines the units.
    train : list of ndarray of shape (n_frames_i, 49)
        The training part in protocol units.
    test : ndarray of shape (626, 49)
        The test part in protocol units.
    real_std : ndarray of shape (49,)
        Each feature's standard deviation over all real frames.
    gait_feature : int
        The column of the gait feature (``GAIT_CHANNEL``) among the 49.
    feature_names : list of str
        The 49 features' channel names.
    skeleton : Skeleton
        The data's skeleton.
    frame_rate : float
        Frames per second.

    Examples
    --------
    Made by :func:`protocol_data`; the lines that read the MIT file are
    skipped when the examples are tested.

    >>> from skgru.datasets import fetch_mit_walking
    >>> from skgru.forecasting import protocol_data
    >>> data = protocol_data(fetch_mit_walking())  # doctest: +SKIP
    >>> [seq.shape for seq in data.fit_part()], data.validation().shape  # doctest: +SKIP
    ([(438, 49), (260, 49), (2002, 49)], (500, 49))
    >>> data.validation_split().test.shape  # doctest: +SKIP
    (500, 49)
    """

    raw_train: list
    raw_test: np.ndarray
    protocol: MocapNormalizer
    train: list
    test: np.ndarray
    real_std: np.ndarray
    gait_feature: int
    feature_names: list
    skeleton: object
    frame_rate: float

    def fit_part(self):
        """The training part without the validation tail (protocol units).

        Returns
        -------
        sequences : list of ndarray of shape (n_frames_i, 49)
        """
        *first, last = self.train
        return [*first, last[:-VALIDATION_FRAMES]]

    def validation(self):
        """The validation tail (protocol units).

        Returns
        -------
        frames : ndarray of shape (500, 49)
        """
        return self.train[-1][-VALIDATION_FRAMES:]

    def validation_split(self):
        """The same split one level down: the fit part to train, the validation tail to test.

        What parameters are chosen on; the units stay the protocol's.

        Returns
        -------
        data : ProtocolData
        """
        *first, last = self.raw_train
        return replace(
            self,
            raw_train=[*first, last[:-VALIDATION_FRAMES]],
            raw_test=last[-VALIDATION_FRAMES:],
            train=self.fit_part(),
            test=self.validation(),
        )


def protocol_data(walking):
    """Split the MIT walking data by the protocol.

    Parameters
    ----------
    walking : Bunch
        From :func:`~skgru.datasets.load_mit_walking`.

    Returns
    -------
    data : ProtocolData

    Examples
    --------
    The MIT file gives ``protocol_data(fetch_mit_walking())``. Any Bunch of
    its layout will do: three sequences, the last longer than 2,502 frames,
    and a channel named ``"lknee_ry"``. Here a small random stand-in:

    >>> import numpy as np
    >>> from sklearn.utils import Bunch
    >>> from skgru.forecasting import protocol_data
    >>> rng = np.random.RandomState(0)
    >>> walking = Bunch(data=[rng.normal(size=(n, 3)) for n in (40, 30, 2600)],
    ...                 channel_names=["lhip_rx", "lknee_ry", "root_z"],
    ...                 skeleton=None, frame_rate=30.0)
    >>> data = protocol_data(walking)
    >>> [seq.shape for seq in data.train], data.test.shape, data.gait_feature
    ([(40, 3), (30, 3), (2502, 3)], (98, 3), 1)
    """
    sequences = walking.data
    if len(sequences) != 3 or sequences[2].shape[0] <= TRAIN_END:
        raise ValueError(
            f"The MIT walking data must have 3 sequences, the last longer than {TRAIN_END} frames."
        )
    raw_train = [sequences[0], sequences[1], sequences[2][:TRAIN_END]]
    raw_test = sequences[2][TRAIN_END:]
    protocol = MocapNormalizer().fit(sequences)
    names = [walking.channel_names[c] for c in protocol.feature_columns_]
    return ProtocolData(
        raw_train=raw_train,
        raw_test=raw_test,
        protocol=protocol,
        train=protocol.transform(raw_train),
        test=protocol.transform(raw_test),
        real_std=np.concatenate(protocol.transform(sequences)).std(axis=0),
        gait_feature=names.index(GAIT_CHANNEL),
        feature_names=names,
        skeleton=walking.skeleton,
        frame_rate=float(walking.frame_rate),
    )
