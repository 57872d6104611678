"""Join the learning curves of several ``cnnav compare --baselines`` runs into one figure.

    python docs/merge_curves.py OUT.png RUN [RUN ...]

Each RUN is a compare's directory with a ``learning_curve.json``; the joining is
:func:`cnnav.jobs.baseline_report.merge_curves` (the first run's point wins where two runs
have one at the same training actions). It is how docs/baselines_curve.png joins the
15,000- and 150,000-action runs of docs/baselines.md: a line's points up to 15,000 actions
come from the 15,000-action runs, those beyond from the 150,000-action run (for a deep-RL
learner, snapshots of that run's trainings; for a motor map, learning runs of that budget).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from cnnav.draw.baseline import plot_learning_curves
from cnnav.jobs.baseline_report import merge_curves

if __name__ == "__main__":
    if len(sys.argv) < 3:
        raise SystemExit(__doc__)
    files = [Path(a) / "learning_curve.json" for a in sys.argv[2:]]
    missing = [str(f) for f in files if not f.is_file()]
    if missing:  # a compare without --baselines, or with baseline.curve_points 0
        print(f"error: no learning curve: {', '.join(missing)}", file=sys.stderr)
        sys.exit(2)
    try:
        merged = merge_curves([json.loads(f.read_text()) for f in files])
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(2)
    print(plot_learning_curves(merged, Path(sys.argv[1])))
