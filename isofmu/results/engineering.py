"""What an engineer reads off a time history besides the peaks: signed extremes with their
times, the base-shear coefficient and the bearing force over weight, isolated/fixed reduction
ratios, the modal table, and the response spectra of the ground and of each level (the floor
spectrum at the equipment's support above all) with the demand at the equipment's period.

All of it is computed from the series the FMU returned and from the model's parameters
(``isofmu.analysis.model``), so the summary, the tables and the report show one set of numbers."""

import math

import numpy as np

from ..analysis import linearisation
from ..analysis import model, spectra
from ..fmu.constants import GRAVITY as G

#: level -> the series its spectrum is of: absolute accelerations (ground: the record)
SPECTRUM_LEVELS = {"ground": None, "base": "base.acceleration",
                   "structure": "structure.acceleration",
                   "equipment": "equipment.acceleration"}
#: the floor the equipment stands on: its spectrum gives the equipment's demand
FLOOR = "structure"
#: (name, output, the weight it is divided by, description)
COEFFICIENTS = (
    ("base_shear_coefficient", "structure.base_shear", ("structure.mass", "equipment.mass"),
     "V / W: base shear over the weight above the isolation plane, (m_s + m_e) g"),
    ("bearing_force_over_weight", "bearing.force",
     ("structure.mass", "equipment.mass", "base.mass"),
     "F_b / W: bearing force over the total weight carried, (m_e + m_s + m_b) g"),
)


#: values a sweep can report besides the peaks of FMU outputs: name -> (unit, description)
SWEEP_METRICS = {
    "floor.spectral_demand": ("m/s2", "floor (structure) PSa at the equipment period T_e, "
                              "broadened by [spectra] broadening, at the first [spectra] "
                              "damping: what the equipment's support demands of it"),
}


def unit_of(name):
    """The unit of an FMU output or of a sweep metric."""
    return SWEEP_METRICS[name][0] if name in SWEEP_METRICS else model.OUTPUT_UNITS[name]


def point_values(runner, accel, step, outputs, params, settings):
    """A sweep point's values, in ``outputs`` order: the peak of each FMU output (the FMU's
    running peaks where it has them, as ``runner.peaks``) and each of SWEEP_METRICS from a
    second run that returns the floor's acceleration history."""
    plain = [o for o in outputs if o not in SWEEP_METRICS]
    values = dict(zip(plain, runner.peaks(accel, step, plain, params=params).tolist())) \
        if plain else {}
    if len(plain) < len(outputs):
        floor = runner.run(accel, step, [SPECTRUM_LEVELS[FLOOR]], params=params)[:, 0]
        p = model.parameters(params)
        values["floor.spectral_demand"] = spectral_demand(step, floor, p, settings)["psa_m_s2"][0]
    return [values[o] for o in outputs]


#: deformations engineers check against limits: (output, description)
DEFORMATIONS = (
    ("structure.drift", "x_s - x_b: storey drift, the superstructure's deformation"),
    ("equipment.deformation", "x_e - x_s: the equipment mounting's stretch (anchor bolts)"),
)


def needed_outputs():
    """The FMU outputs these quantities are computed from (the FMU is asked for them even if
    the scenario's [simulation] outputs does not list them)."""
    names = [o for o in SPECTRUM_LEVELS.values() if o]
    names += [output for _, output, _, _ in COEFFICIENTS] + [o for o, _ in DEFORMATIONS]
    # a nonlinear bearing's loop: its equivalent linear bearing and the modal table's k_eff
    return list(dict.fromkeys(names + list(linearisation.NEEDED) + [linearisation.VELOCITY]))


def extremes(times, y):
    """Signed maximum and minimum with their (first) times."""
    i, j = int(np.argmax(y)), int(np.argmin(y))
    return {"max": float(y[i]), "max_time_s": float(times[i]),
            "min": float(y[j]), "min_time_s": float(times[j])}


def quantities(times, series, p):
    """Drift and equipment deformation (m), V/W and F_b/W as signed extremes with times and
    the peak |value|; a fixed base has no bearing (omitted)."""
    out = {}
    for output, text in DEFORMATIONS:
        entry = extremes(times, series[output])
        out[output] = dict(entry, peak=max(abs(entry["max"]), abs(entry["min"])),
                           unit=model.OUTPUT_UNITS[output], description=text)
    for name, output, masses, text in COEFFICIENTS:
        if output == "bearing.force" and p["fixed_base"]:
            continue
        weight = G * sum(p[m] for m in masses)
        entry = extremes(times, series[output] / weight)
        entry["peak"] = max(abs(entry["max"]), abs(entry["min"]))
        entry["unit"] = "1"
        entry["description"] = text
        out[name] = entry
    return out


def modal(p, series=None):
    """The modal table of ``isofmu modal``: periods, frequencies, shapes, participation factors
    and effective masses (eq. 22.12), lowest mode first; with ``bearing``, the k_b they were
    computed with and which stiffness that is. A nonlinear bearing has no one stiffness: with a
    run's ``series`` its loop's k_eff at the case's peak base displacement (ASCE 7-16 eq.
    17.8-1, ``linearisation.of_run``), else the law's small-amplitude stiffness (bilinear k_1;
    a sliding law: linearisation.LinearisationError)."""
    lin = None if p["fixed_base"] else (
        linearisation.of_run(p, series) if series is not None else linearisation.at_displacement(p))
    q = lin.parameters(p) if lin else p
    omega, shapes, participation, effective = model.modes(q)
    table = {"frequencies_rad_s": omega.tolist(),
             "periods_s": [2 * math.pi / w if w > 0 else math.inf for w in omega],
             "shapes": shapes.tolist(), "participation": participation.tolist(),
             "effective_mass_kg": effective.tolist(),
             "total_mass_kg": float(sum(q[m] for m in model.interface.MASSES
                                        if not (q["fixed_base"] and m == "base.mass")))}
    if lin is not None:
        table["bearing"] = lin.json()
    return table


def reduction(cases, params):
    """{case: {output or quantity: peak / peak of the reference}} with the first fixed-base
    case as the reference, for every peak both have and the reference's is not zero (also the
    drift, deformation and V/W); None without a fixed-base case."""
    ref = next((name for name in cases if params[name]["fixed_base"]), None)
    if ref is None:
        return None
    def peaks(entry):  # the output peaks, then the engineering quantities' peaks
        return {**{o: pk["peak"] for o, pk in entry["peaks"].items()},
                **{q: v["peak"] for q, v in entry.get("engineering", {}).items()}}
    out = {"reference": ref}
    reference = peaks(cases[ref])
    for name, entry in cases.items():
        if name != ref:
            out[name] = {o: v / reference[o] for o, v in peaks(entry).items()
                         if reference.get(o, 0.0) != 0.0}
    return out


def level_series(ground, series):
    return {level: ground if output is None else series[output]
            for level, output in SPECTRUM_LEVELS.items()}


def case_spectra(h, ground, series, settings):
    """{level: Spectra} of the absolute acceleration of each level, all in one pass."""
    levels = level_series(ground, series)
    s = spectra.response_spectra(np.vstack(list(levels.values())), h, settings.periods,
                                 settings.dampings)
    return {level: spectra.Spectra(s.periods, s.dampings, s.sd[i])
            for i, level in enumerate(levels)}


def spectral_demand(h, floor, p, settings):
    """The floor's PSa at the equipment's period T_e = 2 pi / w_e, unbroadened and from the
    spectrum broadened by +-settings.broadening (ASCE 4), on a dense period grid of the band."""
    period = 2 * math.pi / math.sqrt(p["equipment.stiffness"] / p["equipment.mass"])
    band = np.linspace((1 - settings.broadening) * period, (1 + settings.broadening) * period,
                       61) if settings.broadening > 0 else np.array([period])
    s = spectra.response_spectra(floor, h, np.union1d(band, [period]), settings.dampings)
    at = s.psa[:, int(np.searchsorted(s.periods, period))]
    return {"level": FLOOR, "period_s": period, "broadening": settings.broadening,
            "psa_m_s2": spectra.demand_at(s, period, settings.broadening).tolist(),
            "psa_at_period_m_s2": at.tolist()}


def spectra_json(level_spectra):
    return {level: {"psa_m_s2": s.psa.tolist(), "psv_m_s": s.psv.tolist(),
                    "sd_m": s.sd.tolist()} for level, s in level_spectra.items()}


def spectra_columns(level_spectra):
    """(columns, header) of a case's spectra CSV: the period, then PSa, PSv and Sd of every
    level and damping."""
    first = next(iter(level_spectra.values()))
    columns, names = [first.periods], ["period [s]"]
    for level, s in level_spectra.items():
        for d, zeta in enumerate(s.dampings):
            tag = f"{level} {zeta * 100:g}%"
            columns += [s.psa[d], s.psv[d], s.sd[d]]
            names += [f"{tag} PSa [m/s2]", f"{tag} PSv [m/s]", f"{tag} Sd [m]"]
    return columns, names


def equivalent_linear_entries(scenario, out_dir, result, summary):
    """The equivalent linear properties of every nonlinear case into summary.json, and the
    force-displacement plot of every isolated case if the scenario's outputs include
    linearisation.NEEDED."""
    isolated = [c for c in scenario.cases if not c.params["fixed_base"]]
    for case in isolated:
        s = result.series[case.name]
        if linearisation.is_nonlinear(case.params):
            entry = linearisation.loop_of(case.params, s)
            if entry is None:
                entry = {"law": linearisation.laws.law_of(case.params).name,
                         "note": "the bearing did not move (x_b = 0 throughout): no loop"}
            else:
                window = entry.pop("peak_cycle_window_s_index")
                entry["peak_cycle_window_s"] = [float(result.times[i]) for i in window]
            summary["cases"][case.name]["equivalent_linear"] = entry
    if not isolated or not all(o in scenario.outputs for o in linearisation.NEEDED):
        return []  # the loops are drawn when the scenario records what they show
    from . import figures
    return figures.hysteresis(out_dir, scenario.description or scenario.name,
                              [(c.name, c.params['bearing.model'], result.series[c.name])
                               for c in isolated])
