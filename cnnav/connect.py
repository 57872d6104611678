"""Which robot a phase drives: the pymunk simulator, a P3-AT over serial, or MobileSim over TCP."""

from __future__ import annotations

from dataclasses import dataclass

from cnnav.errors import CnnavError

ROBOT_KINDS = ("sim", "p3at", "mobilesim")


@dataclass(frozen=True)
class RobotSpec:
    """``kind`` sim | p3at | mobilesim; ``port``/``baud`` for the serial P3-AT, ``host``
    ("HOST[:PORT]") for MobileSim."""

    kind: str = "sim"
    port: str | None = None
    baud: int = 9600
    host: str | None = None

    def __post_init__(self):
        if self.kind not in ROBOT_KINDS:
            raise CnnavError(f"--robot: {self.kind!r}: choose {', '.join(ROBOT_KINDS)}")
        if self.kind == "sim" and (self.port or self.host):
            raise CnnavError("--port / --host need --robot p3at or --robot mobilesim")
        if self.kind == "p3at" and not self.port:
            raise CnnavError("--robot p3at needs --port (e.g. --port /dev/ttyUSB0)")
        if self.kind == "p3at" and self.host:
            raise CnnavError("--host is for --robot mobilesim; the P3-AT takes --port")
        if self.kind == "mobilesim" and self.port:
            raise CnnavError("--port is for --robot p3at; MobileSim takes --host HOST[:PORT]")

    @property
    def simulated(self) -> bool:
        return self.kind == "sim"


def make_robot(spec: RobotSpec | None, config, arena):
    """A fresh robot of ``spec`` in ``arena`` (close it, or use ``with``)."""
    if spec is None or spec.kind == "sim":
        from cnnav.robot.sim import SimRobot

        return SimRobot(config, arena)
    from cnnav.p3at import open_robot

    return open_robot(spec.kind, config, arena, port=spec.port, baud=spec.baud, host=spec.host)
