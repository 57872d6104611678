"""What the loop hands to recorders: one :class:`StepRecord` per action.

Recording is kept out of the model: the controller returns its :class:`Decision` and
:class:`Outcome`, the phase loop puts them with the readings into a ``StepRecord`` and passes it
to every :class:`Recorder` (MCAP log, learning curves, ...). Model code never imports a log or
plot library.

Every field of the record, down to the readings, the decision, the reward and the action, is
declared once with its unit and description (:func:`cnnav.quantities.quantity`);
:func:`cnnav.quantities.flat_quantities` gives its flat view, from which the log's ``/metrics``
schema and messages are derived. A new logged quantity is one new field on the dataclass that
owns it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from cnnav.model.controller import Decision, Outcome
from cnnav.quantities import quantity, unlogged
from cnnav.robot.interface import Reading


@dataclass(frozen=True, slots=True)
class StepRecord:
    """One action of a learn or test phase: ``before`` -> ``decision`` -> act -> ``after`` ->
    ``outcome``. The simulated time after the action is ``after.time_s`` [s]."""

    step: int = quantity("action index from 0", "action")
    phase: str = quantity("'learn' or 'test'")
    before: Reading = unlogged("the reading the decision was made on (pose before the action)")
    decision: Decision = quantity("what the controller decided on the reading before")
    outcome: Outcome = quantity("reward and learning after the action")
    n_patterns: int = quantity("patterns in the pattern vector after the action", "count")
    after: Reading = quantity("the reading after the action")


class Recorder(Protocol):
    """Receives the run's records. ``close`` must leave a complete, valid output."""

    def record(self, rec: StepRecord) -> None: ...

    def close(self) -> None: ...
