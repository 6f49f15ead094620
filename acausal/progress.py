"""Progress bars for long runs (simulations, sweeps, fits, exports), off when not wanted.

``with progress(total=n, desc="sweep") as bar: ... bar.update()`` shows a tqdm bar when the
output is a terminal, tqdm is installed (``pip install acausal[progress]``) and progress is
not switched off (``enabled=False``, or the environment variable ``ACAUSAL_PROGRESS=0``);
otherwise the bar is a silent stand-in with the same methods, so callers need no branches.
With ``delay`` the bar appears only once the run has taken that long, so short simulations
and fits print nothing.

One bar at a time: while a bar is open, bars of the runs inside it (the simulations of a
sweep, the export inside ``acausal demo``) stay silent, and so do worker processes (of a
sweep), whose bars would write over the parent's.

Where bars are shown: :func:`~acausal.simulate` (simulated time), :func:`~acausal.fit`
(IPOPT iterations), :func:`~acausal.sweep` (runs done), :func:`~acausal.export_fmu`
(phases: code generation, compile, package) and ``acausal demo``.
"""

import multiprocessing
import os
import sys
import threading

__all__ = ["progress", "progress_enabled", "DELAY"]

#: Seconds a simulation or fit runs before its bar appears (quick runs print nothing).
DELAY = 2.0

_lock = threading.Lock()
_open = 0   # bars currently shown in this process


class _Silent:
    """Stand-in for a tqdm bar that does nothing."""

    #: Whether the bar is drawn (callers skip work that only feeds a bar).
    shown = False

    def update(self, n=1):
        """Ignore ``n`` completed steps."""

    def set_description(self, desc):
        """Ignore a new description."""

    def set_postfix_str(self, text):
        """Ignore a status text."""

    def close(self):
        """Nothing to close."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


class _Shown:
    """A tqdm bar that, once closed, lets the next outermost run show its own."""

    shown = True

    def __init__(self, bar):
        self._bar = bar
        self._closed = False

    def update(self, n=1):
        """Count ``n`` more completed steps."""
        self._bar.update(n)

    def set_description(self, desc):
        """Change the label."""
        self._bar.set_description(desc)

    def set_postfix_str(self, text):
        """Show a status text after the bar."""
        self._bar.set_postfix_str(text)

    def close(self):
        """Remove the bar."""
        global _open
        if not self._closed:
            self._closed = True
            self._bar.close()
            with _lock:
                _open -= 1

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


def progress_enabled(enabled=None, stream=None):
    """Whether a bar should be shown: asked for (or not refused) and writing to a terminal
    or a notebook.

    ``enabled=True`` forces it on; otherwise no bar is shown while another is open, in a
    worker process, with ``ACAUSAL_PROGRESS=0`` or when ``stream`` (default stderr) is
    neither a terminal nor a Jupyter kernel's output (where tqdm.auto draws a widget).
    """
    if enabled is not None:
        return bool(enabled)
    if _open or multiprocessing.parent_process() is not None:
        return False
    if os.environ.get("ACAUSAL_PROGRESS", "").strip().lower() in ("0", "false", "no", "off"):
        return False
    stream = sys.stderr if stream is None else stream
    return bool(getattr(stream, "isatty", lambda: False)()) or _in_notebook(stream)


def _in_notebook(stream):
    """Whether ``stream`` is the output of a Jupyter kernel (ipykernel's OutStream)."""
    kernel = sys.modules.get("ipykernel.iostream")
    return kernel is not None and isinstance(stream, getattr(kernel, "OutStream", ()))


def progress(total=None, desc="", unit="step", enabled=None, delay=0.0, bar_format=None):
    """A progress bar (context manager with ``update(n)``, ``set_description``,
    ``set_postfix_str``, ``close``).

    Parameters
    ----------
    total : int, optional
        Number of steps, if known.
    desc : str
        Label shown before the bar.
    unit : str
        Name of one step.
    enabled : bool, optional
        Force the bar on or off; by default it is on for terminals only (see
        :func:`progress_enabled`).
    delay : float
        Seconds to wait before the bar is first drawn.
    bar_format : str, optional
        tqdm's layout of the bar (e.g. a float ``total`` shown as ``{n:.4g}/{total:.4g}``).
    """
    global _open
    if not progress_enabled(enabled):
        return _Silent()
    try:
        from tqdm.auto import tqdm
    except ImportError:  # optional dependency: no bar rather than an error
        return _Silent()
    bar = tqdm(total=total, desc=desc, unit=unit, leave=False, file=sys.stderr, delay=delay,
               bar_format=bar_format)
    with _lock:
        _open += 1
    return _Shown(bar)
