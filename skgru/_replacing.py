"""Files written beside their destination and moved over it in one step.

A write that fails (a full disk, an interrupt, an error while a figure is
drawn) then leaves the file that was there, rather than a half-written one.
"""

import os
import secrets
import stat
from contextlib import contextmanager

#: The bytes of the destination's name that a temporary name keeps.
_ROOT_BYTES = 64


@contextmanager
def replacing(path):
    """Yield a temporary path beside ``path``; once the block succeeds it replaces ``path``.

    The temporary name keeps ``path``'s extension, which writers such as
    ``np.save`` and matplotlib read the format from. A file that is replaced
    keeps its permissions; a new one gets those that ``open`` gives. The
    new file, and the rename, are synced to disk.
    """
    path = os.fspath(path)
    # A link is written through, as open() writes through it: replacing the
    # link itself would leave its target with the old contents.
    if os.path.islink(path):
        path = os.path.realpath(path)
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise FileNotFoundError(f"Cannot write {path!r}: the folder {folder!r} does not exist.")
    root, suffix = os.path.splitext(os.path.basename(path))
    # The root shortened: a destination name near the file system's limit
    # (255 bytes) must leave room for the marks of a temporary name.
    root = root.encode("utf-8")[:_ROOT_BYTES].decode("utf-8", "ignore")
    temporary = os.path.join(folder, f".{root}.{secrets.token_hex(8)}.part{suffix}")
    try:
        yield temporary
        # On disk before the rename, or a crash could leave the destination's
        # name pointing at data that was never written.
        _sync(temporary)
        if os.path.exists(path):
            os.chmod(temporary, stat.S_IMODE(os.stat(path).st_mode))
        os.replace(temporary, path)
    except BaseException:
        if os.path.exists(temporary):
            os.remove(temporary)
        raise
    _sync(folder)


def _sync(path):
    """``fsync`` a file or, to make a rename durable, a folder, where the platform allows it."""
    try:
        descriptor = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(descriptor)
    except OSError:
        pass
    finally:
        os.close(descriptor)
