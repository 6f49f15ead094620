"""Ideal translational sensors (MSL Translational.Sensors).

Sensors take no force (absolute sensors) or pass the force through unchanged (force and
power sensors, which join their two flanges rigidly). Measurements are RealOutputs with MSL's
names (``s``, ``v``, ``a``, ``s_rel``, ``v_rel``, ``a_rel``, ``f``, ``power``).
"""

from acausal import RealOutput, Variable, der

from .interfaces import PartialAbsoluteSensor, PartialRelativeSensor

__all__ = [
    "PositionSensor", "SpeedSensor", "AccSensor", "RelPositionSensor", "RelSpeedSensor",
    "RelAccSensor", "ForceSensor", "PowerSensor", "MultiSensor",
]


class PositionSensor(PartialAbsoluteSensor):
    """Absolute position of the flange, output ``s`` [m]."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.s = RealOutput("Absolute position of flange as output signal", unit="m")

    def equations(self):
        return super().equations() + [self.s == self.flange.s]


class SpeedSensor(PartialAbsoluteSensor):
    """Absolute velocity of the flange, output ``v`` [m/s]."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.v = RealOutput("Absolute velocity of flange as output signal", unit="m/s")

    def equations(self):
        return super().equations() + [self.v == der(self.flange.s)]


class AccSensor(PartialAbsoluteSensor):
    """Absolute acceleration of the flange, output ``a`` [m/s2]; ``v`` [m/s] is its velocity."""

    v = Variable(unit="m/s", description="Absolute velocity of flange")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.a = RealOutput("Absolute acceleration of flange as output signal", unit="m/s2")

    def equations(self):
        return super().equations() + [self.v == der(self.flange.s), self.a == der(self.v)]


class RelPositionSensor(PartialRelativeSensor):
    """Relative position ``s_rel = flange_b.s - flange_a.s`` [m] as output."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.s_rel = RealOutput("Relative distance between two flanges (= flange_b.s - "
                                "flange_a.s) as output signal", unit="m")

    def equations(self):
        return super().equations() + [
            self.s_rel == self.flange_b.s - self.flange_a.s,
            0 == self.flange_a.f,
        ]


class RelSpeedSensor(PartialRelativeSensor):
    """Relative velocity ``v_rel = der(s_rel)`` [m/s] as output; ``s_rel`` [m] is a variable."""

    s_rel = Variable(unit="m",
                     description="Relative distance between two flanges (flange_b.s - flange_a.s)")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.v_rel = RealOutput("Relative velocity between two flanges (= der(flange_b.s) - "
                                "der(flange_a.s)) as output signal", unit="m/s")

    def equations(self):
        return super().equations() + [
            self.s_rel == self.flange_b.s - self.flange_a.s,
            self.v_rel == der(self.s_rel),
            0 == self.flange_a.f,
        ]


class RelAccSensor(PartialRelativeSensor):
    """Relative acceleration ``a_rel = der(v_rel)`` [m/s2] as output."""

    s_rel = Variable(unit="m",
                     description="Relative distance between two flanges (flange_b.s - flange_a.s)")
    v_rel = Variable(unit="m/s",
                     description="Relative velocity between two flanges (der(flange_b.s) - "
                                 "der(flange_a.s))")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.a_rel = RealOutput("Relative acceleration between two flanges (= der(v_rel)) as "
                                "output signal", unit="m/s2")

    def equations(self):
        return super().equations() + [
            self.s_rel == self.flange_b.s - self.flange_a.s,
            self.v_rel == der(self.s_rel),
            self.a_rel == der(self.v_rel),
            0 == self.flange_a.f,
        ]


class ForceSensor(PartialRelativeSensor):
    """Force transmitted from flange_a to flange_b, output ``f = flange_a.f`` [N]."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.f = RealOutput("Force in flange_a and flange_b (f = flange_a.f = -flange_b.f) "
                            "as output signal", unit="N")

    def equations(self):
        return super().equations() + [
            self.flange_a.s == self.flange_b.s,
            self.flange_a.f == self.f,
        ]


class PowerSensor(PartialRelativeSensor):
    """Power flowing into flange_a, output ``power = flange_a.f*der(flange_a.s)`` [W]."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.power = RealOutput("Power in flange flange_a as output signal", unit="W")

    def equations(self):
        return super().equations() + [
            self.flange_a.s == self.flange_b.s,
            self.power == self.flange_a.f * der(self.flange_a.s),
        ]


class MultiSensor(PartialRelativeSensor):
    """Force ``f`` [N], velocity ``v`` [m/s] and power ``power = f*v`` [W] at flange_a."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.power = RealOutput("Power in flange flange_a as output signal", unit="W")
        self.f = RealOutput("Force in flange_a and flange_b (f = flange_a.f = -flange_b.f) "
                            "as output signal", unit="N")
        self.v = RealOutput("Absolute velocity of flange as output signal", unit="m/s")

    def equations(self):
        return super().equations() + [
            self.flange_a.s == self.flange_b.s,
            self.f == self.flange_a.f,
            self.v == der(self.flange_a.s),
            self.power == self.f * self.v,
        ]
