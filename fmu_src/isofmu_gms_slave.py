"""Entry module of the GroundMotionSource FMU (the one pythonfmu 0.7.0 loads).

Thin for the same reason as ``isofmu_slave``: at every instantiation the wrapper re-executes this
file with the module's dict as globals, keeps every class it finds there alive, and then
Py_DECREFs the module dict, which it only borrowed. So this file defines no class of its own, it
binds the class of ``isofmu_gms`` (imported once per process), and each execution adds the one
unowned reference to its globals that the wrapper's decref consumes. Its name, and the name of
``isofmu_gms``, differ from every module of the other FMUs of the system: in a Python host all
FMUs built with pythonfmu share one interpreter and one ``sys.modules``.
"""

import ctypes

ctypes.pythonapi.Py_IncRef.argtypes = [ctypes.py_object]
ctypes.pythonapi.Py_IncRef.restype = None
ctypes.pythonapi.Py_IncRef(globals())

from isofmu_gms import GroundMotionSource  # noqa: E402  (after the balancing incref)
