"""Robots behind one interface: the pymunk simulator (:mod:`cnnav.robot.sim`) and, later, the
P3-AT serial link. Importing this package loads the interface only (no pymunk)."""

from cnnav.robot.interface import Action, Pose, Reading, Robot, RobotClosedError, wrap_deg

__all__ = ["Action", "Pose", "Reading", "Robot", "RobotClosedError", "wrap_deg"]
