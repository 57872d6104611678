"""The ceiling's contexts: a reading's bin in a small table indexed by the stimuli themselves.

The ``ceiling`` policy (:class:`cnnav.model.policies.CeilingPolicy`) modulates the same three
reflexes as the motor map, with weights k = (k_o, k_a, k_p) in [0, 1] looked up in a table
instead of the RD-CNN's pattern: its row is the reading's *context*, from the sensors the
controller sees (never the ground truth):

* the front pair's range d_F [m], cut at ``front_m`` (e.g. 0.6, 1.2: near, middle, far);
* the target sensor: not heard, or heard with |p| cut at ``phase_deg`` (e.g. 30: ahead,
  aside).

Context index ``front_bin * (len(phase_deg) + 2) + target_bin``, target_bin 0 = not heard,
1.. = |p| bins. A black-box search over such tables (:mod:`cnnav.jobs.ceiling`) gives what
one family of modulations of the reflexes can do in an arena: a bound to measure the motor
map against, not a bound on every controller.
"""

from __future__ import annotations

import bisect
from collections.abc import Sequence
from itertools import pairwise

from cnnav.robot.interface import Reading


def n_contexts(front_m: Sequence[float], phase_deg: Sequence[float]) -> int:
    """Rows of a ceiling table with these bin edges [m], [deg]."""
    return (len(front_m) + 1) * (len(phase_deg) + 2)


def context(d_front_m: float, phase_deg: float | None, front_m: Sequence[float],
            phase_edges_deg: Sequence[float]) -> int:
    """The row of a reading with front range ``d_front_m`` [m] and sensed target phase
    ``phase_deg`` [deg] (None: not heard) for bin edges ``front_m`` [m] and
    ``phase_edges_deg`` [deg, of |p|], both increasing."""
    f = bisect.bisect_right(front_m, d_front_m)
    t = 0 if phase_deg is None else 1 + bisect.bisect_right(phase_edges_deg, abs(phase_deg))
    return f * (len(phase_edges_deg) + 2) + t


def reading_context(reading: Reading, front_m: Sequence[float],
                    phase_edges_deg: Sequence[float]) -> int:
    """:func:`context` of a reading's sensors (the front pair and the target sensor)."""
    phase = reading.target_phase_deg if reading.target_detected else None
    return context(reading.d_front, phase, front_m, phase_edges_deg)


def _bin_labels(edges: Sequence[float], name: str, unit: str, no_edges: str) -> list[str]:
    """A label per bin that ``edges`` cut ``name`` into, e.g. ``d_F<0.6 m``,
    ``0.6<=d_F<1.2 m``, ``d_F>=1.2 m``; ``[no_edges]`` without edges."""
    e = list(edges)
    if not e:
        return [no_edges]
    return ([f"{name}<{e[0]:g}{unit}"]
            + [f"{lo:g}<={name}<{hi:g}{unit}" for lo, hi in pairwise(e)]
            + [f"{name}>={e[-1]:g}{unit}"])


def context_names(front_m: Sequence[float], phase_edges_deg: Sequence[float]) -> list[str]:
    """A label per row, e.g. ``d_F<0.6 m, |p|<30`` (for tables and figures)."""
    fronts = _bin_labels(front_m, "d_F", " m", "any d_F")
    targets = ["unheard", *_bin_labels(phase_edges_deg, "|p|", "", "heard")]
    return [f"{f}, {t}" for f in fronts for t in targets]
