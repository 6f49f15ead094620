"""What the SUNDIALS solvers say while they run, kept for the error they end in.

casadi writes the solvers' messages ("At t = 0.99998, mxstep steps taken before reaching
tout.") to Python's ``sys.stderr``, and its exception gives only the return flag
(``CV_TOO_MUCH_WORK``). :func:`recording` passes every message through to the stream as
before and also records the ones written by the calling thread while it runs, so that a
failed integration can say at which instant it stopped.

``sys.stderr`` is wrapped while some thread records, and given back when the last one
stops (if nothing replaced it meanwhile).
"""

import re
import sys
import threading
from contextlib import contextmanager

__all__ = ["recording", "failure_time"]

_lock = threading.Lock()
_active = 0
_local = threading.local()


class _Tee:
    """A text stream that forwards to ``target`` and copies into the calling thread's
    record, if it keeps one."""

    def __init__(self, target):
        self.target = target

    def write(self, text):
        record = getattr(_local, "record", None)
        if record is not None:
            record.append(text)
        return self.target.write(text)

    def flush(self):
        self.target.flush()

    def __getattr__(self, name):   # isatty, encoding, fileno, ...: the stream's own
        return getattr(self.target, name)


@contextmanager
def recording():
    """Record what the solvers write to ``sys.stderr`` in this thread: yields the list
    of the texts written (still shown as before)."""
    global _active
    record = []
    outer = getattr(_local, "record", None)
    with _lock:
        if not isinstance(sys.stderr, _Tee):
            sys.stderr = _Tee(sys.stderr)
        _active += 1
    _local.record = record
    try:
        yield record
    finally:
        _local.record = outer
        if outer is not None:
            outer.extend(record)
        with _lock:
            _active -= 1
            if not _active and isinstance(sys.stderr, _Tee):
                sys.stderr = sys.stderr.target


_TIME = re.compile(r"\bt\s*=\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)")


def failure_time(record):
    """The instant of the last ``t = ...`` a solver message names, or None."""
    found = None
    for text in record:
        for match in _TIME.finditer(text):
            found = float(match.group(1))
    return found
