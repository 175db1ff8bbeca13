"""The vocabulary of an FMU's interface table: one ``Variable`` per FMU variable.

Each model declares its variables once, as a tuple of ``Variable`` in value-reference order (the
value reference is the position). Everything else derives from that tuple: the runtime's value
array, type checks and set rules (``runtime``), the model description and documentation written
by the build, the scenario keys the host tools accept, and the tests. Standard library only: this
module ships inside the FMUs.
"""

from typing import NamedTuple

REAL, INTEGER, BOOLEAN = "Real", "Integer", "Boolean"
INPUT, PARAMETER, CALCULATED, OUTPUT = "input", "parameter", "calculatedParameter", "output"


class Variable(NamedTuple):
    """One FMU variable, with every attribute FMI 2.0 and our tools need.

    ``start`` is the value at instantiation (written to the model description for inputs and
    parameters; outputs and calculated parameters are computed). ``quantity`` names the
    physical quantity (FMI's ``quantity``, and the declared type); ``depends`` lists the
    variables an output or calculated parameter depends on during initialisation
    (``InitialUnknowns``); outputs never depend directly on an input (no direct feedthrough).
    """

    name: str
    type: str
    causality: str
    variability: str
    start: object
    unit: str = None
    quantity: str = None
    description: str = ""
    min: object = None
    max: object = None
    depends: tuple = ()

    @property
    def has_start(self):
        """FMI 2.0: inputs and parameters carry a start value, computed variables do not."""
        return self.causality in (INPUT, PARAMETER)


def input_(name, unit, quantity, description, start=0.0):
    return Variable(name, REAL, INPUT, "continuous", start, unit, quantity, description)


def parameter(name, start, description, unit=None, quantity=None, type=REAL, min=None,
              max=None):
    if type != REAL:
        unit = quantity = None
    return Variable(name, type, PARAMETER, "fixed", start, unit, quantity, description, min, max)


def output(name, unit, quantity, description, depends=()):
    return Variable(name, REAL, OUTPUT, "continuous", 0.0, unit, quantity, description,
                    depends=tuple(depends))


def calculated(name, unit, quantity, description, depends, min=None):
    return Variable(name, REAL, CALCULATED, "fixed", float("nan"), unit, quantity, description,
                    min, None, tuple(depends))


def names(variables, causality=None):
    """Names of the variables (of one causality), in value-reference order."""
    return [v.name for v in variables if causality is None or v.causality == causality]


def value_reference(variables, name):
    for vr, v in enumerate(variables):
        if v.name == name:
            return vr
    raise KeyError(name)
