"""The experiment a model carries: horizon, output interval and tolerance.

The counterpart of Modelica's ``experiment(StartTime=..., StopTime=..., Interval=...,
Tolerance=...)`` annotation. A model with an attribute ``experiment`` (an
:class:`Experiment`) is simulated with those settings wherever a call to
:func:`~acausal.simulate` leaves them out, and its FMU's ``DefaultExperiment`` carries
them::

    m.experiment = Experiment(stop_time=3.0, interval=1e-3)
    res = simulate(m)                     # 0 .. 3 s every 1 ms, rtol 1e-6
"""

from dataclasses import dataclass

from .errors import ParameterError

__all__ = ["Experiment", "experiment_of", "run_settings", "DEFAULT_STOP_TIME", "DEFAULT_RTOL",
           "DEFAULT_ATOL"]

#: Settings of a run that neither the call nor the model's experiment gives.
DEFAULT_STOP_TIME = 1.0
DEFAULT_RTOL = 1e-6
DEFAULT_ATOL = 1e-8


@dataclass(frozen=True)
class Experiment:
    """Simulation settings of a model.

    Parameters
    ----------
    stop_time : float
        End of the horizon [s].
    interval : float
        Output interval [s].
    tolerance : float
        Relative tolerance of the integrator; the absolute tolerance is
        ``tolerance * atol_factor``.
    start_time : float
        Start of the horizon [s].
    atol_factor : float
        Ratio of absolute to relative tolerance; the default 1e-2 keeps states of size
        ~1e-2 (positions in cm, small angles) resolved to the relative tolerance. An MSL
        example whose states carry a small ``nominal`` (which scales the absolute tolerance
        of Modelica tools per state) uses that nominal here, since ``simulate()`` takes one
        absolute tolerance for all states.
    """

    stop_time: float
    interval: float
    tolerance: float = DEFAULT_RTOL
    start_time: float = 0.0
    atol_factor: float = 1e-2

    def __post_init__(self):
        if not (self.stop_time > self.start_time and self.interval > 0
                and self.tolerance > 0 and self.atol_factor > 0):
            raise ParameterError(f"invalid experiment {self}: give stop_time > start_time "
                                 "and positive interval, tolerance and atol_factor")

    @property
    def atol(self):
        return self.tolerance * self.atol_factor

    def options(self, tolerance=None):
        """Keyword arguments for :func:`acausal.simulate`.

        Parameters
        ----------
        tolerance : float, optional
            Override of the relative tolerance (e.g. tighter for acceptance tests).
        """
        rtol = self.tolerance if tolerance is None else tolerance
        return {"start_time": self.start_time, "stop_time": self.stop_time,
                "interval": self.interval, "rtol": rtol, "atol": rtol * self.atol_factor}

    def run(self, model, tolerance=None, **kwargs):
        """Simulate ``model`` with these settings; ``kwargs`` go to :func:`acausal.simulate`."""
        from .simulation import simulate
        return simulate(model, **{**self.options(tolerance), **kwargs})


def experiment_of(model):
    """The :class:`Experiment` of a model (or of the model a ReducedModel was built from),
    or None."""
    found = getattr(model, "experiment", None)
    return found if isinstance(found, Experiment) else None


def run_settings(experiment, start_time=None, stop_time=None, interval=None, rtol=None,
                 atol=None):
    """``(start_time, stop_time, interval, rtol, atol)`` of a run: those given, else the
    ``experiment``'s (an :class:`Experiment` or None), else the defaults; checked (a
    ParameterError names a bad one)."""
    given = experiment.options() if experiment is not None else {}
    start_time = given.get("start_time", 0.0) if start_time is None else start_time
    stop_time = given.get("stop_time", DEFAULT_STOP_TIME) if stop_time is None else stop_time
    if not stop_time > start_time:
        raise ParameterError(f"stop_time ({stop_time}) must be greater than start_time "
                             f"({start_time})")
    if interval is None:
        # The experiment's interval only where the horizon is the experiment's too.
        same = given and (start_time, stop_time) == (given["start_time"], given["stop_time"])
        interval = given["interval"] if same else (stop_time - start_time) / 500
    if not interval > 0:
        raise ParameterError(f"interval must be positive, got {interval}")
    rtol = given.get("rtol", DEFAULT_RTOL) if rtol is None else rtol
    atol = given.get("atol", DEFAULT_ATOL) if atol is None else atol
    if not (rtol > 0 and atol > 0):
        raise ParameterError(f"rtol and atol must be positive, got rtol={rtol}, atol={atol}")
    return start_time, stop_time, interval, rtol, atol
