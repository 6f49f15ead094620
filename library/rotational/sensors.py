"""Ideal rotational sensors (MSL Rotational.Sensors).

Absolute sensors take no torque; torque and power sensors join their two flanges rigidly
and pass the torque through. Measurements are RealOutputs with MSL's names (``phi``, ``w``,
``a``, ``phi_rel``, ``w_rel``, ``a_rel``, ``tau``, ``power``).
"""

from acausal import RealOutput, Variable, der

from .interfaces import PartialAbsoluteSensor, PartialRelativeSensor

__all__ = [
    "AngleSensor", "SpeedSensor", "AccSensor", "RelAngleSensor", "RelSpeedSensor",
    "RelAccSensor", "TorqueSensor", "PowerSensor", "MultiSensor",
]


class AngleSensor(PartialAbsoluteSensor):
    """Absolute angle of the flange, output ``phi`` [rad]."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.phi = RealOutput("Absolute angle of flange as output signal", unit="rad")

    def equations(self):
        return super().equations() + [self.phi == self.flange.phi]


class SpeedSensor(PartialAbsoluteSensor):
    """Absolute angular velocity of the flange, output ``w`` [rad/s]."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.w = RealOutput("Absolute angular velocity of flange as output signal", unit="rad/s")

    def equations(self):
        return super().equations() + [self.w == der(self.flange.phi)]


class AccSensor(PartialAbsoluteSensor):
    """Absolute angular acceleration, output ``a`` [rad/s2]; ``w`` [rad/s] is the speed."""

    w = Variable(unit="rad/s", description="Absolute angular velocity of flange")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.a = RealOutput("Absolute angular acceleration of flange as output signal",
                            unit="rad/s2")

    def equations(self):
        return super().equations() + [self.w == der(self.flange.phi), self.a == der(self.w)]


class RelAngleSensor(PartialRelativeSensor):
    """Relative angle ``phi_rel = flange_b.phi - flange_a.phi`` [rad] as output."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.phi_rel = RealOutput("Relative angle between two flanges (= flange_b.phi - "
                                  "flange_a.phi) as output signal", unit="rad")

    def equations(self):
        return super().equations() + [
            self.phi_rel == self.flange_b.phi - self.flange_a.phi,
            0 == self.flange_a.tau,
        ]


class RelSpeedSensor(PartialRelativeSensor):
    """Relative angular velocity ``w_rel = der(phi_rel)`` [rad/s] as output."""

    phi_rel = Variable(unit="rad",
                       description="Relative angle between two flanges (flange_b.phi - "
                                   "flange_a.phi)")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.w_rel = RealOutput("Relative angular velocity between two flanges (= "
                                "der(flange_b.phi) - der(flange_a.phi)) as output signal",
                                unit="rad/s")

    def equations(self):
        return super().equations() + [
            self.phi_rel == self.flange_b.phi - self.flange_a.phi,
            self.w_rel == der(self.phi_rel),
            0 == self.flange_a.tau,
        ]


class RelAccSensor(PartialRelativeSensor):
    """Relative angular acceleration ``a_rel = der(w_rel)`` [rad/s2] as output."""

    phi_rel = Variable(unit="rad",
                       description="Relative angle between two flanges (flange_b.phi - "
                                   "flange_a.phi)")
    w_rel = Variable(unit="rad/s", description="Relative angular velocity between two flanges")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.a_rel = RealOutput("Relative angular acceleration between two flanges as output "
                                "signal", unit="rad/s2")

    def equations(self):
        return super().equations() + [
            self.phi_rel == self.flange_b.phi - self.flange_a.phi,
            self.w_rel == der(self.phi_rel),
            self.a_rel == der(self.w_rel),
            0 == self.flange_a.tau,
        ]


class TorqueSensor(PartialRelativeSensor):
    """Torque transmitted from flange_a to flange_b, output ``tau = flange_a.tau`` [N.m]."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.tau = RealOutput("Torque in flange flange_a and flange_b (tau = flange_a.tau = "
                              "-flange_b.tau) as output signal", unit="N.m")

    def equations(self):
        return super().equations() + [
            self.flange_a.phi == self.flange_b.phi,
            self.flange_a.tau == self.tau,
        ]


class PowerSensor(PartialRelativeSensor):
    """Power flowing into flange_a, output ``power = flange_a.tau*der(flange_a.phi)`` [W]."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.power = RealOutput("Power in flange flange_a as output signal", unit="W")

    def equations(self):
        return super().equations() + [
            self.flange_a.phi == self.flange_b.phi,
            self.power == self.flange_a.tau * der(self.flange_a.phi),
        ]


class MultiSensor(PartialRelativeSensor):
    """Torque ``tau`` [N.m], speed ``w`` [rad/s] and power ``power = tau*w`` [W] at flange_a."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.power = RealOutput("Power in flange flange_a as output signal", unit="W")
        self.w = RealOutput("Absolute angular velocity of flange_a as output signal",
                            unit="rad/s")
        self.tau = RealOutput("Torque in flange flange_a and flange_b (tau = flange_a.tau = "
                              "-flange_b.tau) as output signal", unit="N.m")

    def equations(self):
        return super().equations() + [
            self.flange_a.phi == self.flange_b.phi,
            self.w == der(self.flange_a.phi),
            self.tau == self.flange_a.tau,
            self.power == self.tau * self.w,
        ]
