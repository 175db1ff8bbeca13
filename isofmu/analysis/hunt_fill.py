"""Hunt-and-fill (Vamvatsikos & Cornell 2002, Earthq. Eng. Struct. Dyn. 31(3); 2004, 33(11)
sec. 4): the intensities one record is run at, each chosen from the runs before it, to find
the first exceedance of every limit state with few runs. The hunt goes up from ``start`` by a
step that grows (``step``, then ``step * growth``, ...) until every limit state is exceeded;
the fill bisects, limit state by limit state, the bracket between the highest intensity that
does not exceed and the lowest that does until it is no wider than ``tolerance``; at most
``max_runs`` runs. Pure: the same runs give the same next intensity, so a resumed study plans
the same rounds. ``runs`` is a list of (intensity, [peak per limit state]) in the order run."""

import math


def exceeds(peak, capacity):
    """The exceedance test of every IDA (the stripes' too, isofmu.studies.ida; elementwise on
    arrays): reaching the capacity exceeds it."""
    return peak >= capacity


def crossing(lo, y_lo, hi, y_hi, capacity):
    """Where the IDA curve, linear from (lo, y_lo) to (hi, y_hi), reaches ``capacity``: the
    first exceedance between a run below it and one at or above it (hunt brackets, stripes)."""
    return hi if y_hi == y_lo else lo + (capacity - y_lo) * (hi - lo) / (y_hi - y_lo)


def bracket(runs, k, capacity):
    """(below, its peak, above, its peak) of limit state ``k``: ``above`` the lowest intensity
    whose run exceeds, ``below`` the highest run under it (0 and a peak of 0 before any: a
    scaled response starts at the origin); None where no run exceeds."""
    over = [(im, e[k]) for im, e in runs if exceeds(e[k], capacity)]
    if not over:
        return None
    hi, y_hi = min(over)
    under = [(im, e[k]) for im, e in runs if im < hi]
    lo, y_lo = max(under) if under else (0.0, 0.0)
    return lo, y_lo, hi, y_hi


def next_intensity(runs, capacities, hunt, ceiling=math.inf):
    """The intensity of the record's next run, or None when it is done (every limit state
    bracketed within the tolerance, the budget spent, or the hunt past ``ceiling``: the
    largest intensity a record may be scaled to). ``hunt``: the HuntSettings."""
    if len(runs) >= hunt.max_runs:
        return None
    if not runs:
        return hunt.start
    brackets = [bracket(runs, k, c) for k, c in enumerate(capacities)]
    if any(b is None for b in brackets):  # hunt: the step grows with every run so far
        try:
            nxt = runs[-1][0] + hunt.step * hunt.growth ** (len(runs) - 1)
        except OverflowError:  # past 1.8e308: past any ceiling
            return None
        return nxt if nxt <= ceiling else None
    for lo, _, hi, _ in brackets:  # fill, the limit states in their order
        mid = 0.5 * (lo + hi)
        if hi - lo > hunt.tolerance and lo < mid < hi:
            return mid
    return None


def first_exceedance(runs, k, capacity):
    """The intensity of limit state ``k``'s first exceedance: the record's IDA curve linear
    across the final bracket (as the stripes' curve is linear between stripes); NaN where no
    run exceeds."""
    b = bracket(runs, k, capacity)
    if b is None:
        return math.nan
    return crossing(*b, capacity)
