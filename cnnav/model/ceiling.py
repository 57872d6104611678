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


def context_names(front_m: Sequence[float], phase_edges_deg: Sequence[float]) -> list[str]:
    """A label per row, e.g. ``d_F<0.6 m, |p|<30`` (for tables and figures)."""
    fronts = []
    edges = list(front_m)
    for i in range(len(edges) + 1):
        if i == 0:
            fronts.append(f"d_F<{edges[0]:g} m" if edges else "any d_F")
        elif i == len(edges):
            fronts.append(f"d_F>={edges[-1]:g} m")
        else:
            fronts.append(f"{edges[i - 1]:g}<=d_F<{edges[i]:g} m")
    targets = ["unheard"]
    pe = list(phase_edges_deg)
    for i in range(len(pe) + 1):
        if i == 0:
            targets.append(f"|p|<{pe[0]:g}" if pe else "heard")
        elif i == len(pe):
            targets.append(f"|p|>={pe[-1]:g}")
        else:
            targets.append(f"{pe[i - 1]:g}<=|p|<{pe[i]:g}")
    return [f"{f}, {t}" for f in fronts for t in targets]
