"""Integer seeds drawn from a ``random_state``, leaving the global generators alone.

Every source of randomness in a fit (torch's generator for the weights and
the noise, numpy's for the shuffling and the split) is seeded from one int
drawn here, so an int ``random_state`` reproduces a fit and None never
touches numpy's global generator.
"""

import numpy as np
from sklearn.utils import check_random_state


def seeds_from(random_state, n_seeds):
    """``n_seeds`` int seeds (int64 array) drawn from ``random_state``.

    None draws fresh entropy rather than from numpy's global generator.
    """
    if random_state is None:
        return (np.random.SeedSequence().generate_state(n_seeds) >> 1).astype(np.int64)
    rng = check_random_state(random_state)
    return rng.randint(np.iinfo(np.int32).max, size=n_seeds).astype(np.int64)


def seed_from(random_state):
    """One int seed drawn from ``random_state`` (see :func:`seeds_from`)."""
    return int(seeds_from(random_state, 1)[0])
