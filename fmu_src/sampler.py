"""A uniformly sampled record, its value and its slope at any time: the one sampler of the
project.

The GroundMotionSource FMU plays a record through it, and ``isofmu run`` takes the structure's
inputs from it too, so the SSP system (source FMU -> structure FMU) and ``isofmu run`` feed the
structure the same numbers, bit for bit. Between samples the record is a line (first-order
hold); ``slope_at`` gives that line's slope over the interval that starts at t, which is the
structure FMU's ``ground_acceleration_slope`` for a communication step starting at t.
Standard library only (ships inside the FMU). Its C twin, operation for operation, is
``native/sampler.c`` (the native GroundMotionSource; tests/fmu/test_native_source_fmu.py holds
them bit for bit).
"""

import json
import math

#: in sample intervals: a time this close to a sample time is that sample (a master's
#: accumulated time, a few ulp off the grid, still hits the sample exactly)
SNAP = 1e-9


class RecordError(ValueError):
    """A record that cannot be used; the message names the file and what is wrong."""


class Record:
    """Samples ``accel[k]`` at t = k dt, k = 0 .. n-1 (a record starts at its first sample)."""

    def __init__(self, dt, accel, source=""):
        accel = [float(a) for a in accel]
        if not (isinstance(dt, (int, float)) and dt > 0.0 and math.isfinite(dt)):
            raise RecordError(f"{source}: dt = {dt!r} must be a positive number of seconds")
        if len(accel) < 2:
            raise RecordError(f"{source}: holds {len(accel)} sample(s); a record needs two")
        if not all(math.isfinite(a) for a in accel):
            raise RecordError(f"{source}: a sample is not finite")
        self.dt, self.accel, self.source = float(dt), accel, source
        self.n = len(accel)
        self.t_end = (self.n - 1) * self.dt
        self.pga = max(abs(a) for a in accel)

    def at(self, t):
        """The record at time t: the sample itself at a sample time (to SNAP), the linear
        interpolation between samples, and 0 outside the record (the ground is at rest)."""
        x = t / self.dt
        k = round(x)
        if abs(x - k) <= SNAP:
            return self.accel[k] if 0 <= k < self.n else 0.0
        i = math.floor(x)
        if i < 0 or i >= self.n - 1:
            return 0.0
        a0 = self.accel[i]
        return a0 + (x - i) * (self.accel[i + 1] - a0)

    def slope_at(self, t):
        """The slope of the record over the interval that starts at t: (a_{k+1} - a_k) / dt
        of the segment holding [t, t + dt) (a time within SNAP of a sample time starts that
        sample's segment), and 0 from the last sample on and before the first."""
        x = t / self.dt
        k = round(x)
        i = k if abs(x - k) <= SNAP else math.floor(x)
        if i < 0 or i >= self.n - 1:
            return 0.0
        return (self.accel[i + 1] - self.accel[i]) / self.dt

    def scaled(self, factor):
        """The record with every sample multiplied by ``factor``."""
        return Record(self.dt, [factor * a for a in self.accel], self.source)

    def to_json(self):
        """The record as shipped in an FMU's resources (values round-trip exactly)."""
        return json.dumps({"source": self.source, "dt": self.dt, "accel": self.accel})

    @classmethod
    def from_json(cls, path):
        try:
            with open(path, encoding="utf-8") as f:
                data = json.load(f)
            return cls(data["dt"], data["accel"], data.get("source", str(path)))
        except RecordError:
            raise
        except (OSError, ValueError, KeyError, TypeError, RecursionError) as err:
            raise RecordError(f"{path}: cannot be read ({type(err).__name__}: {err})") from None
