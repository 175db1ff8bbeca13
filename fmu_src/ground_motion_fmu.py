"""The GroundMotionSource FMU: the runtime bound to the sampler (thin).

Output semantics, chosen so that the source drops in front of IsolatedStructureEquipment: at a
communication point t the outputs are the scaled record's value and its slope over the interval
starting at t (``sampler.Record.at`` and ``slope_at`` of the record times ``scale``). The values
at the start time are available in initialisation mode and after fmi2ExitInitializationMode;
after fmi2DoStep(t, h) they are those at t + h. A master that sets the structure's inputs at t_n
from these outputs at t_n and then steps both from t_n (Jacobi, as libcosim and fmpy's SSP master
do) thus feeds the structure the record's line over [t_n, t_n + h] (a first-order hold; without
the slope connection, its value held) -- exactly what ``isofmu run`` does.
"""

import math
import os

from . import runtime
from .ground_motion_interface import RECORD_FILE, VARIABLES
from .sampler import Record, RecordError
from .variables import value_reference

_OUTPUT, _SLOPE, _SCALE, _PGA, _END = (value_reference(VARIABLES, n) for n in (
    "ground_acceleration", "ground_acceleration_slope", "scale", "peak_ground_acceleration",
    "record_end_time"))
_RECORDS = {}  # path -> Record or RecordError (a record is read once per process)


def load_record(path):
    if path not in _RECORDS:
        try:
            _RECORDS[path] = Record.from_json(path)
        except RecordError as err:
            _RECORDS[path] = err
    return _RECORDS[path]


class GroundMotionSource(runtime.Slave):
    """Ground acceleration from the El Centro 1940 NS record shipped in the FMU, scaled."""

    VARIABLES = VARIABLES

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._record = load_record(os.path.join(self.resources or "", RECORD_FILE))
        self._scaled = None  # the record times scale: what is played (as isofmu run scales)

    def _play(self, t):
        """The outputs at communication point t: the scaled record's value and slope there."""
        rec = self._scaled
        self._v[_OUTPUT], self._v[_SLOPE] = rec.at(t), rec.slope_at(t)

    def refresh(self):
        """Calculated parameters, and the outputs at the start time until the first step."""
        v, rec = self._v, self._record
        scale = v[_SCALE]
        if isinstance(rec, Record) and math.isfinite(scale):
            v[_PGA], v[_END] = abs(scale) * rec.pga, rec.t_end
            if self._state & (runtime.INSTANTIATED | runtime.INITIALIZATION):
                self._scaled = rec.scaled(scale)
                self._play(self.start_time)
        else:
            v[_PGA] = v[_END] = math.nan

    def initialize(self):
        if isinstance(self._record, RecordError):
            raise runtime.ModelError(f"the ground-motion record cannot be used: {self._record}")
        scale = self._v[_SCALE]
        if not math.isfinite(scale):
            raise runtime.ModelError(f"parameter scale = {scale!r} is invalid: it must be finite")
        if not math.isfinite(self.start_time):
            raise runtime.ModelError(f"start time {self.start_time!r} is not finite")
        self._scaled = self._record.scaled(scale)

    def step(self, current_time, step_size):
        t = current_time + step_size
        if not step_size > 0.0 or t - t != 0.0:
            return (f"communication step size {step_size!r} from {current_time!r} must be "
                    "positive and finite")
        self._play(t)
        return True

    def extra_state(self):
        return {"start": self.start_time}

    def restore(self, state, parameters_changed):
        start = state.get("start")
        if isinstance(start, bool) or not isinstance(start, (int, float)):
            raise runtime.ModelError(f"start time {start!r} is not a number")
        if start - start != 0.0:
            raise runtime.ModelError(f"start time {start!r} is not finite")
        self.start_time = float(start)
        scale = self._v[_SCALE]
        if isinstance(self._record, Record) and math.isfinite(scale):
            self._scaled = self._record.scaled(scale)
