"""The isolated building as one block of a system: an SSP 1.0 file (System Structure and
Parameterization) in which GroundMotionSource's ground_acceleration and its slope drive the
inputs of the same names of IsolatedStructureEquipment (a first-order hold of the record, as
``isofmu run`` gives it), and four hosts that run it (OMSimulator, by hand, a fifth).

``write_ssp(dir)`` writes ``<dir>/isolated_building.ssp``: a zip holding ``SystemStructure.ssd``
and the two FMUs under their model identifiers, by default the native ones (no Python needed:
``resources/GroundMotionSourceNative.fmu``, ``resources/IsolatedStructureEquipmentNative.fmu``),
with ``flavour="pythonfmu"`` the pythonfmu ones (``GroundMotionSource.fmu``,
``IsolatedStructureEquipment.fmu``). The SSD holds, as SSP 1.0 prescribes and as libcosim's SSP
loader reads them:

* the two components with typed connectors (``<ssc:Real unit=.../>``; libcosim requires the
  type): the source's outputs, the structure's inputs and all its outputs;
* the connections (``CONNECTED``);
* a parameter set bound inline to each component, both named ``PARAMETER_SET`` (variable names
  are the FMU's): the
  source's ``scale`` = 3.4155 / 3.417 (the Handbook's PGA over the record's), the structure's
  Table 22.2 parameters, ``fixed_base`` = false, ``integrator`` = 1 (exact);
* the units, and a DefaultExperiment 0 .. 53.76 s with the step 0.02 s in libcosim's
  annotation (``com.opensimulationplatform``: ``osp:FixedStepAlgorithm baseStepSize``); SSP 1.0
  has no standard place for a step size;
* OMSimulator's annotation on ``ssd:System`` (``org.openmodelica``: ``oms:SimulationInformation``
  with ``oms:FixedStepMaster description="oms-ma" stepSize``): OMSimulator takes the system's type
  (a weakly coupled co-simulation system) only from it, and without it fails with "[NewSystem]
  internal error".

Hosts (all Jacobi: every component steps from t_n with the inputs set from outputs at t_n):

* ``run_libcosim``: libcosim's SSP loader (``CosimExecution.from_ssp_file``) reads the whole
  file: components, connection, parameter sets, step. Parameters it cannot apply are only
  logged as warnings.
* ``run_fmpy``: ``fmpy.ssp.simulation.simulate_ssp`` (fmpy 0.3.32) reads the components,
  connectors and connections, but ignores the SSD's parameter bindings and DefaultExperiment:
  ``fmpy_parameter_set`` turns the bindings into the one parameter set it accepts (hierarchical
  names ``<component>.<variable>``, Python-typed values: fmpy sets a Boolean to ``value != 0.0``,
  which is True for the string "false"), and ``default_experiment`` reads the times. Its result
  holds the connectors only, one row per step, the values after the step labelled with the
  step's start time and no row for the start time; its inputs start at 0.0 instead of the
  connected output's initial value, so its first step sees neither the record's first value
  (0 here: the record starts at rest) nor its first slope (-0.7 m/s3): its response differs
  from ``isofmu run``'s by the response to that first 0.02 s segment (about 2e-4 of the peaks
  of El Centro). libcosim initialises the connections and matches ``isofmu run`` bit for bit.
* ``run_fmpy_jacobi``: the FMUs of the file through fmpy's FMU2Slave, wired by the SSD's
  connections and parameter bindings by a master written here, which (as libcosim) sets every
  connected input from its output at the start before the first step: ``isofmu run``'s inputs.
* ``run_ecos``: the Ecos engine (ecospy) from the file (components, connections, the parameter set
  by its name ``PARAMETER_SET``, the step given).
"""

import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

from ..packaging import fmus
from .. import __version__, paths
from ..fmu import structure_interface as interface
from ..packaging.fmufile import model_description
from ..packaging.model_description import value_text
from ..results.output import atomic, lock

SSP_NAME = "isolated_building.ssp"
SSD_NAME = "SystemStructure.ssd"
SCENARIO_COPY = paths.SCENARIOS / "system" / SSD_NAME
SYSTEM_NAME = "isolated_building"
SOURCE, STRUCTURE = "ground", "building"  # component (instance) names
#: the FMUs of each flavour (``write_ssp``'s default: the native ones, no Python needed)
FLAVOURS = {"native": (fmus.NATIVE_SOURCE, fmus.NATIVE),
            "pythonfmu": (fmus.SOURCE, fmus.STRUCTURE)}
HANDBOOK_PGA = 3.4155  # m/s2 (341.55 gal, sec. 22.3.4)
#: the source's outputs wired to the structure's inputs of the same name: the record's value
#: and its slope over the coming step (a first-order hold, as ``isofmu run`` gives it)
CONNECTED = interface.INPUT_NAMES
#: the name of both components' parameter sets: a host that applies one set by name (the Ecos
#: engine's --parameterSet) applies the source's scale and the building's Table 22.2 together
PARAMETER_SET = "handbook_el_centro"
#: the structure FMU's default experiment (the El Centro record at its sample interval)
START, STOP, STEP = (interface.DEFAULT_EXPERIMENT[k] for k in ("startTime", "stopTime",
                                                               "stepSize"))

NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
      "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
      "oms": "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd"}
OSP_ANNOTATION = "com.opensimulationplatform"
#: OMSimulator's vendor annotation (OMSimulatorLib/ssd/Tags.cpp: annotation_type; it matches the
#: prefixed names ssd:, ssc:, oms: literally, so the prefixes are these); "oms-ma" is its
#: fixed-step master for weakly coupled (co-simulation) systems
OMS_ANNOTATION = "org.openmodelica"
OMS_MASTER = "oms-ma"


def _q(tag):
    prefix, name = tag.split(":")
    return f"{{{NS[prefix]}}}{name}"


def record_scale():
    """The source's scale that gives the Handbook's PGA: 3.4155 / (the record's PGA, 3.417) --
    computed as ``isofmu run`` computes it for ``scale_to_pga``."""
    from ..inputs.records import read_csv
    return HANDBOOK_PGA / read_csv(paths.ELCENTRO).pga


def structure_parameters():
    """The structure's parameter set: Table 22.2, isolated, exact integrator."""
    params = [(v.name, v.type, v.start) for v in interface.PARAMETERS
              if v.name in interface.PHYSICAL]
    return params + [("fixed_base", "Boolean", False),
                     ("integrator", "Integer", interface.EXACT)]


# ----------------------------------------------------------------------------------------------
# The system structure description
# ----------------------------------------------------------------------------------------------

def model_identifier(fmu):
    """The FMU's co-simulation model identifier: its file name in the SSP's resources/."""
    return model_description(fmu).find("CoSimulation").get("modelIdentifier")


def _interface(fmu):
    """(variables [(name, causality, type, unit)], unit definitions {name: exponents})."""
    md = model_description(fmu)
    units = {}
    for u in md.iter("Unit"):
        base = u.find("BaseUnit")
        units[u.get("name")] = dict(base.attrib) if base is not None else {}
    variables = []
    for sv in md.find("ModelVariables"):
        typed = next(iter(sv))
        variables.append((sv.get("name"), sv.get("causality"), typed.tag, typed.get("unit")))
    return variables, units


def _component(elements, name, source, connectors, parameter_set, description):
    comp = ET.SubElement(elements, _q("ssd:Component"), name=name,
                         type="application/x-fmu-sharedlibrary", source=source,
                         implementation="CoSimulation", description=description)
    conns = ET.SubElement(comp, _q("ssd:Connectors"))
    for var, kind, typ, unit in connectors:
        c = ET.SubElement(conns, _q("ssd:Connector"), name=var, kind=kind)
        ET.SubElement(c, _q(f"ssc:{typ}"), {"unit": unit} if unit else {})
    set_name, params = parameter_set
    pvalues = ET.SubElement(ET.SubElement(ET.SubElement(comp, _q("ssd:ParameterBindings")),
                                          _q("ssd:ParameterBinding")), _q("ssd:ParameterValues"))
    pset = ET.SubElement(pvalues, _q("ssv:ParameterSet"), version="1.0", name=set_name)
    plist = ET.SubElement(pset, _q("ssv:Parameters"))
    for pname, kind, value in params:
        p = ET.SubElement(plist, _q("ssv:Parameter"), name=pname)
        ET.SubElement(p, _q(f"ssv:{kind}"), value=value_text(kind, value))
    return comp


def system_structure(source_fmu, structure_fmu, scale=None, start=START, stop=STOP, step=STEP):
    """SystemStructure.ssd (bytes) for the two FMUs; the connectors come from their model
    descriptions. Deterministic: the same FMU interfaces give the same bytes."""
    for prefix, uri in NS.items():
        ET.register_namespace(prefix, uri)
    scale = record_scale() if scale is None else scale
    src_vars, src_units = _interface(source_fmu)
    str_vars, str_units = _interface(structure_fmu)
    src_conn = [(n, c, t, u) for n, c, t, u in src_vars if c == "output"]
    str_conn = [(n, c, t, u) for n, c, t, u in str_vars if c in ("input", "output")]
    src_names = {n for n, *_ in src_vars}
    for name in CONNECTED:
        if name not in src_names or not any(n == name and c == "input"
                                            for n, c, *_ in str_vars):
            raise ValueError(f"the FMUs lack the {name} output/input")

    root = ET.Element(_q("ssd:SystemStructureDescription"), name=SYSTEM_NAME, version="1.0",
                      generationTool=f"isofmu {__version__}",
                      description="Base-isolated building with equipment (Vibration and Shock "
                                  "Handbook 2005, sec. 22.3) shaken by El Centro 1940 NS")
    root.append(ET.Comment(" Generated by isofmu system; a copy is kept in scenarios/system/. "))
    system = ET.SubElement(root, _q("ssd:System"), name=SYSTEM_NAME,
                           description="ground motion source -> isolated structure")
    elements = ET.SubElement(system, _q("ssd:Elements"))
    _component(elements, SOURCE, f"resources/{model_identifier(source_fmu)}.fmu", src_conn,
               (PARAMETER_SET, [("scale", "Real", scale)]),
               "El Centro 1940 NS accelerogram, scaled to the Handbook's PGA 3.4155 m/s2")
    _component(elements, STRUCTURE, f"resources/{model_identifier(structure_fmu)}.fmu",
               str_conn,
               (PARAMETER_SET, structure_parameters()),
               "Equipment on a superstructure on a base mat on elastomeric bearings "
               "(Table 22.2 parameters, exact integrator)")
    connections = ET.SubElement(system, _q("ssd:Connections"))
    for name in CONNECTED:
        ET.SubElement(connections, _q("ssd:Connection"), startElement=SOURCE,
                      startConnector=name, endElement=STRUCTURE, endConnector=name)
    # OMSimulator's system type and master (SSP 1.0: ssd:Annotations is the System's last child)
    oms = ET.SubElement(ET.SubElement(ET.SubElement(system, _q("ssd:Annotations")),
                                      _q("ssc:Annotation"), type=OMS_ANNOTATION),
                        _q("oms:Annotations"))
    ET.SubElement(ET.SubElement(oms, _q("oms:SimulationInformation")),
                  _q("oms:FixedStepMaster"), description=OMS_MASTER, stepSize=repr(float(step)))

    used = sorted({u for *_, u in src_conn + str_conn if u})
    defs = {**src_units, **str_units}
    units = ET.SubElement(root, _q("ssd:Units"))
    for name in used:
        unit = ET.SubElement(units, _q("ssc:Unit"), name=name)
        ET.SubElement(unit, _q("ssc:BaseUnit"), defs[name])  # fmpy needs the element

    experiment = ET.SubElement(root, _q("ssd:DefaultExperiment"), startTime=repr(float(start)),
                               stopTime=repr(float(stop)))
    annotation = ET.SubElement(ET.SubElement(experiment, _q("ssd:Annotations")),
                               _q("ssc:Annotation"), type=OSP_ANNOTATION)
    ET.SubElement(ET.SubElement(annotation, _q("osp:Algorithm")), _q("osp:FixedStepAlgorithm"),
                  baseStepSize=repr(float(step)))
    ET.indent(root, "  ")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


def write_ssp(directory, source_fmu=None, structure_fmu=None, scale=None, flavour="native"):
    """Write ``<directory>/isolated_building.ssp`` of the FMUs given, else of the ``flavour``'s
    (a key of FLAVOURS) built into dist/ (in a separate process) when missing or stale. Returns
    the path."""
    from ..packaging.build import ensure_built
    source, structure = FLAVOURS[flavour]
    source_fmu = Path(source_fmu) if source_fmu else ensure_built(source)
    structure_fmu = Path(structure_fmu) if structure_fmu else ensure_built(structure)
    directory = Path(directory)
    ssd = system_structure(source_fmu, structure_fmu, scale)

    def write(tmp):
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr(SSD_NAME, ssd)
            z.write(source_fmu, f"resources/{model_identifier(source_fmu)}.fmu")
            z.write(structure_fmu, f"resources/{model_identifier(structure_fmu)}.fmu")
    held = lock(directory, f"--out {directory}")  # the folder's lock, as every command's
    try:
        return atomic(directory / SSP_NAME, write)
    finally:
        if held is not None:
            held.close()


def read_ssd(ssp):
    with zipfile.ZipFile(ssp) as z:
        return ET.fromstring(z.read(SSD_NAME))


def default_experiment(ssp):
    """(start, stop, step) from the SSD: DefaultExperiment and libcosim's step annotation."""
    root = read_ssd(ssp)
    de = root.find("ssd:DefaultExperiment", NS)
    algo = de.find(f"ssd:Annotations/ssc:Annotation[@type='{OSP_ANNOTATION}']/osp:Algorithm/"
                   "osp:FixedStepAlgorithm", NS)
    return (float(de.get("startTime", 0.0)), float(de.get("stopTime")),
            float(algo.get("baseStepSize")))


def output_connectors(ssp):
    """['<component>.<connector>'] of every output connector in the SSD."""
    root = read_ssd(ssp)
    return [f"{comp.get('name')}.{c.get('name')}"
            for comp in root.iterfind("ssd:System/ssd:Elements/ssd:Component", NS)
            for c in comp.iterfind("ssd:Connectors/ssd:Connector", NS)
            if c.get("kind") == "output"]


# ----------------------------------------------------------------------------------------------
# Hosts
# ----------------------------------------------------------------------------------------------

def fmpy_parameter_set(ssp):
    """The SSD's component parameter bindings as the single ParameterSet fmpy's simulate_ssp
    takes: hierarchical names, values of the Python type fmpy's setters expect."""
    from fmpy.ssp.ssd import Parameter, ParameterSet, read_ssd as fmpy_read_ssd
    convert = {"Real": float, "Integer": int, "Boolean": lambda v: v in ("true", "1")}
    parameters = []
    for comp in fmpy_read_ssd(str(ssp)).system.elements:
        for binding in comp.parameterBindings:
            for pset in binding.parameterValues:
                for p in pset.parameters:
                    parameters.append(Parameter(name=f"{comp.name}.{p.name}", type=p.type,
                                                value=convert[p.type](p.value)))
    return ParameterSet(name="ssd parameter bindings", parameters=parameters)


def run_fmpy(ssp):
    """Run the SSP with fmpy's SSP master. Returns {'time': t_1..t_N, '<component>.<connector>':
    values}: the connectors after every step (fmpy records no row for the start time)."""
    import numpy as np
    from fmpy.ssp.simulation import simulate_ssp
    start, stop, step = default_experiment(ssp)
    n = int(round((stop - start) / step))
    # fmpy loops 'while time < stop_time' on an accumulated time: half a step below the stop
    # time gives exactly n steps whatever the rounding
    result = simulate_ssp(str(ssp), start_time=start, stop_time=start + (n - 0.5) * step,
                          step_size=step, parameter_set=fmpy_parameter_set(ssp))
    if len(result) != n:
        raise RuntimeError(f"fmpy made {len(result)} steps, expected {n}")
    out = {"time": start + step * np.arange(1, n + 1)}
    out.update({name: np.asarray(result[name], dtype=float) for name in result.dtype.names
                if name != "time"})
    return out


def libcosim_time_series(observer, slave, vr, n_steps):
    """{step: (time_ns, value)} for steps 0..n_steps. libcosimpy 0.0.6 trims a returned window
    by the count of step numbers equal to 0: fetch until every step is there."""
    got, first = {}, 0
    while first <= n_steps:
        times, steps, values = observer.time_series_real_samples(
            slave, vr, from_step=first, sample_count=n_steps + 1 - first)
        if not steps:
            break
        got.update(zip(steps, zip(times, values)))
        first = max(steps) + 1
    if sorted(got) != list(range(n_steps + 1)):
        raise RuntimeError(f"libcosim time series of slave {slave} vr {vr}: {len(got)} samples "
                           f"of {n_steps + 1}")
    return got


def run_libcosim(ssp, values=()):
    """Run the SSP with libcosim's SSP loader (fixed-step algorithm and parameter sets from the
    file). Returns ({'time': t_0..t_N, '<component>.<connector>': values} for every output
    connector, {'<component>.<variable>': value at the end} for the names in ``values``)."""
    import numpy as np
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy._internal import get_last_error_message

    start, stop, step = default_experiment(ssp)
    n = int(round((stop - start) / step))
    execution = CosimExecution.from_ssp_file(str(ssp))
    slaves = {info.name.decode(): info.index for info in execution.slave_infos()}
    refs = {}
    for comp, index in slaves.items():
        for v in execution.slave_variables(index):
            refs[f"{comp}.{v.name.decode()}"] = (index, v.reference)
    series = CosimObserver.create_time_series(buffer_size=n + 10)
    last = CosimObserver.create_last_value()
    if not (execution.add_observer(series) and execution.add_observer(last)):
        raise RuntimeError(get_last_error_message())
    names = output_connectors(ssp)
    for name in names:
        if not series.start_time_series(*refs[name], CosimVariableType.REAL):
            raise RuntimeError(get_last_error_message())
    if not execution.step(n):
        raise RuntimeError(f"libcosim: {get_last_error_message()}")
    if execution.status().current_time != int(round(stop * 1e9)):
        raise RuntimeError(f"libcosim stopped at {execution.status().current_time} ns")
    out = {}
    for name in names:
        samples = libcosim_time_series(series, *refs[name], n)
        if "time" not in out:
            out["time"] = np.array([samples[k][0] for k in range(n + 1)]) / 1e9
        out[name] = np.array([samples[k][1] for k in range(n + 1)])
    finals = {name: last.last_real_values(refs[name][0], [refs[name][1]])[0] for name in values}
    del series, last, execution  # tear down (fmi2Terminate, fmi2FreeInstance) here
    return out, finals


def run_ecos(ssp, values=()):
    """Run the SSP with the Ecos engine (ecospy): components, connections and the parameter set
    ``PARAMETER_SET`` from the file, the step from its DefaultExperiment annotation. Returns
    ({'time': t_0..t_N, '<component>.<connector>': values} of every output connector (t_0: after
    initialisation), {'<component>.<variable>': value at the end} for the names in ``values``).
    Ecos's time is a sum of steps (53.760000000002805 s after 2688 steps of 0.02 s): the time
    column is t_0 + n h."""
    import numpy as np
    from ecospy import EcosSimulation, SimulationListener
    start, stop, step = default_experiment(ssp)
    n = int(round((stop - start) / step))
    names = output_connectors(ssp)
    ids = [name.replace(".", "::", 1) for name in names]  # Ecos: <instance>::<variable>
    sim = EcosSimulation(step_size=step, ssp_path=str(ssp))
    rows = []

    class Recorder(SimulationListener):
        def post(self, info):
            rows.append([sim.get_real(i) for i in ids])

    try:
        sim.add_listener("isofmu", Recorder())
        if not sim.init(start, PARAMETER_SET):
            raise RuntimeError(f"Ecos: initialisation of {ssp} failed")
        rows.append([sim.get_real(i) for i in ids])
        sim.step(n)
        if len(rows) != n + 1:
            raise RuntimeError(f"Ecos made {len(rows) - 1} steps, expected {n}")
        finals = {name: sim.get_real(name.replace(".", "::", 1)) for name in values}
        sim.terminate()
    finally:
        sim.free()
    data = np.array(rows)
    out = {"time": start + step * np.arange(n + 1)}
    out.update({name: data[:, j] for j, name in enumerate(names)})
    return out, finals


def run_fmpy_jacobi(ssp):
    """Run the SSP's FMUs through fmpy's FMU2Slave with a fixed-step Jacobi master written here
    from the SSD (components, connections, parameter bindings, times): as libcosim and Ecos do,
    and unlike fmpy's simulate_ssp, every connected input is set from its output after
    initialisation, before the first step. Returns {'time': t_0..t_N, '<component>.<connector>':
    values} of every output connector."""
    import tempfile
    import numpy as np
    import fmpy
    from fmpy.fmi2 import FMU2Slave
    start, stop, step = default_experiment(ssp)
    n = int(round((stop - start) / step))
    root = read_ssd(ssp)
    params = {}
    for p in fmpy_parameter_set(ssp).parameters:
        comp, name = p.name.split(".", 1)
        params.setdefault(comp, []).append((name, p.type, p.value))
    names = output_connectors(ssp)
    with tempfile.TemporaryDirectory(prefix="isofmu_ssp_") as tmp:
        with zipfile.ZipFile(ssp) as z:
            z.extractall(tmp)
        slaves, refs = {}, {}
        try:
            for comp in root.iterfind("ssd:System/ssd:Elements/ssd:Component", NS):
                path = str(Path(tmp) / comp.get("source"))
                md = fmpy.read_model_description(path)
                unzipped = fmpy.extract(path, str(Path(tmp) / f"unzipped_{comp.get('name')}"))
                slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipped,
                                  modelIdentifier=md.coSimulation.modelIdentifier,
                                  instanceName=comp.get("name"))
                slaves[comp.get("name")] = slave
                refs.update({f"{comp.get('name')}.{v.name}": v.valueReference
                             for v in md.modelVariables})
                slave.instantiate()
                slave.setupExperiment(startTime=start)
                slave.enterInitializationMode()
                setter = {"Real": slave.setReal, "Integer": slave.setInteger,
                          "Boolean": slave.setBoolean}
                for name, kind, value in params.get(comp.get("name"), []):
                    setter[kind]([refs[f"{comp.get('name')}.{name}"]], [value])
                slave.exitInitializationMode()
            wires = [(c.get("startElement"), refs[f"{c.get('startElement')}."
                                                 f"{c.get('startConnector')}"],
                      c.get("endElement"), refs[f"{c.get('endElement')}.{c.get('endConnector')}"])
                     for c in root.iterfind("ssd:System/ssd:Connections/ssd:Connection", NS)]
            observed = [(name.split(".", 1)[0], refs[name]) for name in names]
            rows = np.empty((n + 1, len(names)))
            for k in range(n + 1):
                for src, out_vr, dst, in_vr in wires:  # outputs at t_k -> inputs over the step
                    slaves[dst].setReal([in_vr], slaves[src].getReal([out_vr]))
                rows[k] = [slaves[c].getReal([vr])[0] for c, vr in observed]
                if k < n:
                    for slave in slaves.values():
                        slave.doStep(currentCommunicationPoint=start + k * step,
                                     communicationStepSize=step)
            for slave in slaves.values():
                slave.terminate()
        finally:
            for slave in slaves.values():
                slave.freeInstance()  # (and unloads the library)
    out = {"time": start + step * np.arange(n + 1)}
    out.update({name: rows[:, j] for j, name in enumerate(names)})
    return out
