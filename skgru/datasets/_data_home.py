"""Where the fetchers keep their downloads."""

import os
from pathlib import Path


def data_home_path(data_home=None):
    """``data_home`` as a path, by default scikit-learn's data folder, ``~`` expanded.

    ``$SCIKIT_LEARN_DATA`` when set, else ``~/scikit_learn_data``, as
    :func:`sklearn.datasets.get_data_home` chooses it; unlike that function,
    nothing is created: a look-up must not make folders.
    """
    if data_home is None:
        data_home = os.environ.get("SCIKIT_LEARN_DATA", os.path.join("~", "scikit_learn_data"))
    path = Path(os.fspath(data_home)).expanduser()
    if path.exists() and not path.is_dir():
        raise ValueError(f"data_home {str(path)!r} is a file, not a folder to keep data sets in.")
    return path
