"""Watching a casadi integrator's progress while it runs, for the progress bar of
``simulate()``.

casadi releases the GIL while a function is evaluated, and an integrator writes each output
point into the result memory when it reaches that point. A thread that looks at that memory
every :data:`PERIOD` seconds therefore sees how far in simulated time one long solver call
has got, without touching the solver: the numbers are those of an unwatched run.
"""

import threading

import numpy as np

__all__ = ["OutputWatch", "PERIOD"]

#: Seconds between two looks at the output memory.
PERIOD = 0.2


class OutputWatch:
    """Context manager: while it is open, ``report(k)`` is called from a thread every
    :data:`PERIOD` seconds with the number ``k`` of output points written so far.

    Parameters
    ----------
    column : numpy.ndarray
        One value per output point (the first state's), a view of the memory the solver
        writes into; set to NaN here, so the first NaN is the next point to come.
    report : callable or None
        Called with the count; None watches nothing (no thread, no NaN fill).
    """

    def __init__(self, column, report):
        self.column, self.report = column, report
        self._stop = threading.Event()
        self._thread = None

    def written(self):
        """Output points written so far (the solver writes them in order)."""
        pending = np.isnan(self.column)
        return int(np.argmax(pending)) if pending.any() else len(self.column)

    def _loop(self):
        while not self._stop.wait(PERIOD):
            self.report(self.written())

    def __enter__(self):
        if self.report is not None and len(self.column):
            self.column[:] = np.nan
            self._thread = threading.Thread(target=self._loop, name="acausal-progress",
                                            daemon=True)
            self._thread.start()
        return self

    def __exit__(self, *exc):
        if self._thread is not None:
            self._stop.set()
            self._thread.join()
        return False
