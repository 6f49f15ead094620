"""The experiment an example carries: horizon, output interval and tolerance.

Every builder in :mod:`library.examples` returns a :class:`~acausal.Model` whose attribute
``experiment`` is an :class:`Experiment`, the counterpart of Modelica's
``experiment(StopTime=..., Interval=..., Tolerance=...)`` annotation::

    m = msl_translational.oscillator()
    res = m.experiment.run(m)            # simulate with the example's own settings
"""

from dataclasses import dataclass

from acausal import simulate

__all__ = ["Experiment", "with_experiment"]


@dataclass(frozen=True)
class Experiment:
    """Simulation settings of an example.

    Parameters
    ----------
    stop_time : float
        End of the horizon [s] (the horizon starts at ``start_time``).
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
    tolerance: float = 1e-6
    start_time: float = 0.0
    atol_factor: float = 1e-2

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
        return simulate(model, **{**self.options(tolerance), **kwargs})


def with_experiment(model, stop_time, interval, tolerance=1e-6, **kwargs):
    """Attach an :class:`Experiment` to ``model`` (as ``model.experiment``) and return it."""
    model.experiment = Experiment(stop_time, interval, tolerance, **kwargs)
    return model
