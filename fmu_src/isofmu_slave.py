"""Entry module of the IsolatedStructureEquipment FMU (the one pythonfmu 0.7.0 loads).

It is deliberately thin. At every instantiation the wrapper re-executes this file with the
module's dict as globals and a fresh locals dict, keeps every class it finds there alive (it
never releases their MRO lists), and then Py_DECREFs the module dict, which it only borrowed.
So this file defines no class of its own, it binds the class of ``isofmu_fmi`` (imported once),
and each execution adds the one unowned reference to its globals that the wrapper's decref
consumes.
"""

import ctypes

ctypes.pythonapi.Py_IncRef.argtypes = [ctypes.py_object]
ctypes.pythonapi.Py_IncRef.restype = None
ctypes.pythonapi.Py_IncRef(globals())

from isofmu_fmi import IsolatedStructureEquipment  # noqa: E402  (after the balancing incref)
