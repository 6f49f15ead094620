"""Atomic file writes: a file is written beside its destination and renamed onto it, so a
failure leaves no half-written file, and it gets the mode a plain ``open()`` would give
(0666 less the umask), not the 0600 of a temporary file."""

import contextlib
import os
import tempfile

__all__ = ["atomic_path"]


def _umask():
    # os.umask can only be read by setting it; set it straight back.
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_path(destination, suffix=".part"):
    """Yield a temporary path beside ``destination``; on normal exit it is renamed onto
    ``destination`` with the mode of a newly created file, on an exception removed."""
    directory = os.path.dirname(os.path.abspath(destination))
    fd, tmp = tempfile.mkstemp(prefix=".", suffix=suffix, dir=directory)
    os.close(fd)
    try:
        yield tmp
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, destination)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
