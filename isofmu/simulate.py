"""Running the FMU from the host with fmpy."""

import numpy as np
import fmpy

from .build import DEFAULT_FMU


def input_signal(time, accel):
    """fmpy input array for ground_acceleration (fmpy interpolates it linearly at communication
    points; the FMU holds each value over the step that follows)."""
    sig = np.empty(len(time), dtype=[("time", np.float64), ("ground_acceleration", np.float64)])
    sig["time"], sig["ground_acceleration"] = time, accel
    return sig


def simulate(time, accel, step, params=None, stop_time=None, outputs=None, fmu=DEFAULT_FMU,
             **kwargs):
    """Drive the FMU with the ground acceleration (time, accel) at communication step ``step``.

    ``params`` maps FMU parameter names to values. Returns fmpy's structured result array.
    """
    stop = float(time[-1]) if stop_time is None else stop_time
    return fmpy.simulate_fmu(str(fmu), start_time=float(time[0]), stop_time=stop,
                             output_interval=step, step_size=step,
                             input=input_signal(time, accel), start_values=params or {},
                             output=outputs, **kwargs)
