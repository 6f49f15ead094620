"""Example models, each carrying its experiment (stop time, output interval, tolerance).

- :mod:`library.examples.textbook` -- the nine systems of the textbook chapter.
- :mod:`library.examples.msl_translational`, :mod:`library.examples.msl_rotational` -- the
  continuous examples of the Modelica Standard Library's mechanics, and
  :mod:`library.examples.msl_hybrid` its examples with events (contact, friction, stops,
  backlash, clutches), rebuilt one-to-one so their results can be compared with the MSL
  reference results (:mod:`library.examples.msl_compare`);
  :mod:`library.examples.msl_drives` its drive-train examples with events (lossy gears,
  one-way clutch, clutch and brake, gear shift, rolling wheel, preloaded spool), and
  :mod:`library.examples.msl_thermal` its heat-loss examples (heat ports into thermal
  networks: HeatLosses, EddyCurrentBrake).
- :mod:`library.examples.msl_blocks` -- Modelica.Blocks.Examples.PID_Controller, a drive
  under LimPID speed control (no reference results given for it).

Every builder returns a :class:`~acausal.Model` whose ``experiment`` attribute is an
:class:`Experiment`; ``model.experiment.run(model)`` simulates it with those settings.
"""

from .experiment import Experiment, with_experiment

__all__ = ["Experiment", "with_experiment"]
