"""The experiment an example carries: horizon, output interval and tolerance.

Every builder in :mod:`library.examples` returns a :class:`~acausal.Model` whose attribute
``experiment`` is an :class:`~acausal.Experiment`, the counterpart of Modelica's
``experiment(StopTime=..., Interval=..., Tolerance=...)`` annotation; ``simulate(m)`` and
the model's FMU take it where the call gives no settings::

    m = msl_translational.oscillator()
    res = simulate(m)                    # the example's own settings
"""

from acausal import Experiment

__all__ = ["Experiment", "with_experiment"]


def with_experiment(model, stop_time, interval, tolerance=1e-6, **kwargs):
    """Attach an :class:`~acausal.Experiment` to ``model`` (as ``model.experiment``) and
    return it."""
    model.experiment = Experiment(stop_time, interval, tolerance, **kwargs)
    return model
