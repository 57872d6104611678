"""Figures, drawn with matplotlib's object API (``matplotlib.figure.Figure`` rendered through the
Agg canvas): no pyplot, no global backend switch. Model code never imports this package.

- :mod:`cnnav.draw.arena`: arena pictures (walls, obstacles, targets, the robot, its sonars)
- :mod:`cnnav.draw.basins`: the basins map and its pattern legend (Fig. 3)
- :mod:`cnnav.draw.learning`: learning curves (Figs. 4 and 7, reward, targets / collisions)
- :mod:`cnnav.draw.trajectory`: test-phase trajectories, distance, pattern sequence (Figs. 8-11)
- :mod:`cnnav.draw.compare`: comparison figures over seeds and Table 4
- :mod:`cnnav.draw.common`: shared helpers and :func:`~cnnav.draw.common.save_png`
"""
