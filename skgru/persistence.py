"""Saving fitted models to disk, and loading them back only when intact.

A plain pickle that was cut short (a full disk, a copy that was interrupted,
a crash while writing) fails deep inside the unpickler with ``EOFError`` or
``UnpicklingError``, and a save that crashes half-way destroys the file it
was replacing. :func:`save` and :func:`load` guard against both:

* :func:`save` writes to a temporary file in the destination's folder and
  renames it over the destination only once it is complete and flushed, so
  the destination always holds either the previous file or the new one;
* the file starts with a small header (a magic string, the format version,
  the skgru version, the payload's length and its SHA-256), so that
  :func:`load` verifies the whole payload before unpickling any of it.

The payload is a pickle: load only files from a source you trust. The
checksum detects damage, not tampering.
"""

import hashlib
import io
import json
import os
import pickle
import secrets

from ._version import __version__

__all__ = ["save", "load"]

MAGIC = b"SKGRU-MODEL\n"
FORMAT_VERSION = 1
# The header is a short JSON document; a larger length means the file is
# not what it claims to be, and is not read into memory.
_MAX_HEADER_BYTES = 64 * 1024
_LENGTH_BYTES = 4


def _check_path(path, name="path"):
    if isinstance(path, (str, os.PathLike)):
        return os.fspath(path)
    raise TypeError(f"{name} must be a str or os.PathLike, got {type(path).__name__}.")


def save(model, path):
    """Save ``model`` to ``path`` atomically, with an integrity header.

    Parameters
    ----------
    model : object
        A fitted estimator or pipeline (anything picklable). skgru
        estimators fitted on a GPU are saved with CPU tensors, so the file
        loads on machines without CUDA.
    path : str or os.PathLike
        Destination file. Its folder must exist. A file already there is
        replaced only once the new one is completely written: if saving fails
        or the process dies, the old file is left as it was.

    Returns
    -------
    path : str
        The path written.

    See Also
    --------
    load : Load a model saved by this function.

    Examples
    --------
    >>> import os, tempfile
    >>> import numpy as np
    >>> from skgru import GRUSequenceRegressor
    >>> from skgru.persistence import load, save
    >>> X = np.random.RandomState(0).normal(size=(4, 10, 2))
    >>> model = GRUSequenceRegressor(hidden_size=3, max_iter=2, random_state=0).fit(X)
    >>> path = os.path.join(tempfile.mkdtemp(), "model.skgru")
    >>> same = load(save(model, path))
    >>> bool(np.array_equal(same.predict(X), model.predict(X)))
    True
    """
    path = _check_path(path)
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise ValueError(f"Cannot save to {path!r}: the folder {folder!r} does not exist.")
    payload = pickle.dumps(model, protocol=pickle.HIGHEST_PROTOCOL)
    header = json.dumps(
        {
            "format": FORMAT_VERSION,
            "skgru_version": __version__,
            "payload_bytes": len(payload),
            "sha256": hashlib.sha256(payload).hexdigest(),
            "type": f"{type(model).__module__}.{type(model).__qualname__}",
        },
        sort_keys=True,
    ).encode("utf-8")

    # A unique name beside the destination: os.replace is atomic only within
    # one file system, and a name of our own never clobbers another writer.
    temporary = os.path.join(
        folder, f".{os.path.basename(path)}.{secrets.token_hex(8)}.tmp"
    )
    # os.open with 0o666 lets the umask set the permissions, as open() would.
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0)
    descriptor = os.open(temporary, flags, 0o666)
    try:
        with os.fdopen(descriptor, "wb") as stream:
            stream.write(MAGIC)
            stream.write(len(header).to_bytes(_LENGTH_BYTES, "big"))
            stream.write(header)
            stream.write(payload)
            stream.flush()
            # On disk before the rename, or a crash could leave the new name
            # pointing at data that was never written.
            os.fsync(stream.fileno())
        os.replace(temporary, path)
    except BaseException:
        try:
            os.remove(temporary)
        except OSError:
            pass
        raise
    _sync_folder(folder)
    return path


def _sync_folder(folder):
    """Make the rename itself durable where the platform allows it."""
    try:
        descriptor = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(descriptor)
    except OSError:
        pass
    finally:
        os.close(descriptor)


def _read_header(stream, path):
    magic = stream.read(len(MAGIC))
    if magic != MAGIC:
        if MAGIC.startswith(magic):
            raise ValueError(
                f"{path!r} is truncated: it ends inside the skgru file header."
            )
        raise ValueError(
            f"{path!r} is not a model file written by skgru.save (it does not "
            "start with the skgru header). A file written by pickle or "
            "joblib.dump is loaded with pickle.load or joblib.load, which "
            "cannot tell a damaged file from a good one."
        )
    raw_length = stream.read(_LENGTH_BYTES)
    if len(raw_length) < _LENGTH_BYTES:
        raise ValueError(f"{path!r} is truncated: it ends inside the skgru file header.")
    length = int.from_bytes(raw_length, "big")
    if length > _MAX_HEADER_BYTES:
        raise ValueError(f"{path!r} is corrupt: its header length ({length} bytes) is invalid.")
    raw = stream.read(length)
    if len(raw) < length:
        raise ValueError(f"{path!r} is truncated: it ends inside the skgru file header.")
    try:
        header = json.loads(raw.decode("utf-8"))
        fields = (header["format"], header["payload_bytes"], header["sha256"])
    except (UnicodeDecodeError, json.JSONDecodeError, KeyError, TypeError) as exc:
        raise ValueError(f"{path!r} is corrupt: its skgru header cannot be read.") from exc
    file_format, n_bytes, digest = fields
    if not isinstance(file_format, int) or file_format > FORMAT_VERSION:
        raise ValueError(
            f"{path!r} was written by skgru {header.get('skgru_version', '?')} in file "
            f"format {file_format!r}; skgru {__version__} reads format "
            f"{FORMAT_VERSION} and older. Upgrade skgru to load it."
        )
    if not isinstance(n_bytes, int) or n_bytes < 0 or not isinstance(digest, str):
        raise ValueError(f"{path!r} is corrupt: its skgru header is invalid.")
    return header


def load(path):
    """Load a model saved by :func:`save`, verifying it first.

    The whole file is read and its length and SHA-256 checked against its
    header before anything is unpickled, so a damaged file raises instead of
    giving back a half-loaded model.

    Parameters
    ----------
    path : str or os.PathLike
        A file written by :func:`save`. Files written by ``pickle`` or
        ``joblib.dump`` are refused (they carry nothing to verify); load them
        with ``pickle.load`` or ``joblib.load``.

    Returns
    -------
    model : object
        The saved estimator or pipeline. A model saved with ``device="cuda"``
        goes back to the GPU when one is present, else it stays on the CPU.

    Raises
    ------
    ValueError
        If the file is not an skgru model file, is truncated or corrupt, was
        written in a newer file format, or holds a model that this version of
        skgru cannot rebuild. The message names the path.

    Warns
    -----
    VersionMismatchWarning
        When the model was saved by another version of skgru.

    See Also
    --------
    save : Save a model atomically with an integrity header.

    Notes
    -----
    Loading unpickles the file, which can run arbitrary code: load only files
    from a source you trust. The checksum detects damage, not tampering.
    """
    path = _check_path(path)
    if not os.path.isfile(path):
        raise ValueError(f"Cannot load {path!r}: no such file.")
    with open(path, "rb") as stream:
        header = _read_header(stream, path)
        expected = header["payload_bytes"]
        # One byte more than announced reveals trailing data.
        payload = stream.read(expected + 1)
    if len(payload) < expected:
        raise ValueError(
            f"{path!r} is truncated: its header announces {expected} bytes of model "
            f"data but only {len(payload)} are there. Save the model again."
        )
    if len(payload) > expected:
        raise ValueError(
            f"{path!r} is corrupt: it holds more data than its header announces."
        )
    if hashlib.sha256(payload).hexdigest() != header["sha256"]:
        raise ValueError(
            f"{path!r} is corrupt: its model data does not match the checksum in "
            "its header. Save the model again."
        )
    try:
        return pickle.load(io.BytesIO(payload))
    except Exception as exc:
        raise ValueError(
            f"{path!r} is intact but holds a {header.get('type', 'model')} saved by "
            f"skgru {header.get('skgru_version', '?')} that skgru {__version__} cannot "
            f"rebuild: {type(exc).__name__}: {exc}"
        ) from exc
