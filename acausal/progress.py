"""Progress bars for long runs (simulations, sweeps, fits, exports), off when not wanted.

``with progress(total=n, desc="sweep") as bar: ... bar.update()`` shows a tqdm bar when the
output is a terminal, tqdm is installed (``pip install acausal[progress]``) and progress is
not switched off (``enabled=False``, or the environment variable ``ACAUSAL_PROGRESS=0``);
otherwise the bar is a silent stand-in with the same methods, so callers need no branches.
"""

import os
import sys

__all__ = ["progress", "progress_enabled"]


class _Silent:
    """Stand-in for a tqdm bar that does nothing."""

    def update(self, n=1):
        """Ignore ``n`` completed steps."""

    def set_description(self, desc):
        """Ignore a new description."""

    def close(self):
        """Nothing to close."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


def progress_enabled(enabled=None, stream=None):
    """Whether a bar should be shown: asked for (or not refused) and writing to a terminal."""
    if enabled is not None:
        return bool(enabled)
    if os.environ.get("ACAUSAL_PROGRESS", "").strip().lower() in ("0", "false", "no", "off"):
        return False
    stream = sys.stderr if stream is None else stream
    return bool(getattr(stream, "isatty", lambda: False)())


def progress(total=None, desc="", unit="step", enabled=None):
    """A progress bar (context manager with ``update(n)``, ``set_description``, ``close``).

    Parameters
    ----------
    total : int, optional
        Number of steps, if known.
    desc : str
        Label shown before the bar.
    unit : str
        Name of one step.
    enabled : bool, optional
        Force the bar on or off; by default it is on for terminals only.
    """
    if not progress_enabled(enabled):
        return _Silent()
    try:
        from tqdm.auto import tqdm
    except ImportError:  # optional dependency: no bar rather than an error
        return _Silent()
    return tqdm(total=total, desc=desc, unit=unit, leave=False, file=sys.stderr)
