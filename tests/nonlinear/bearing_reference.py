"""Independent references for the nonlinear bearings: OpenSeesPy in a subprocess
(opensees_bearings.py) and closed forms. No isofmu import."""

import json
import os
import subprocess
import sys
from importlib.util import find_spec
from pathlib import Path

import numpy as np

#: standard gravity (m/s2), typed in (the weight W = (m_e + m_s + m_b) g)
G = 9.80665


def opensees_bearing_response(p, law, samples, dt, step, record_every=1):
    """OpenSees Newmark (1/2, 1/4) + Newton with the bearing as OpenSees' own material:
    (time, x (e, s, b), absolute a (e, s, b), bearing force) every ``record_every`` steps."""
    lib = Path(find_spec("openseespylinux").origin).parent / "lib"
    env = dict(os.environ, LD_LIBRARY_PATH=f"{lib}:{os.environ.get('LD_LIBRARY_PATH', '')}")
    job = {"params": p, "law": law, "samples": [float(a) for a in samples], "dt": dt,
           "step": step, "record_every": record_every}
    run = subprocess.run([sys.executable, str(Path(__file__).with_name("opensees_bearings.py"))],
                         input=json.dumps(job), capture_output=True, text=True, env=env,
                         timeout=1200)
    if run.returncode != 0:
        raise RuntimeError(f"OpenSees failed: {run.stderr.strip()[-2000:]}")
    out = json.loads(run.stdout[run.stdout.index("{"):])
    return (np.array(out["time"]), np.array(out["x"]), np.array(out["a"]),
            np.array(out["force"]))
