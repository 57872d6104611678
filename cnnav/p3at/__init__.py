"""The real robot: a Pioneer P3-AT over its serial port, or MobileSim over TCP, behind the same
:class:`~cnnav.robot.Robot` interface as the simulator (SPEC §9), and an emulator of both.

- :mod:`cnnav.p3at.codec`: the packet protocol as pure functions;
- :mod:`cnnav.p3at.link`: serial / TCP transport, handshake, reader, keep-alive, safe close;
- :mod:`cnnav.p3at.robot`: :class:`~cnnav.p3at.robot.P3atRobot`, the ``Robot`` on a link;
- :mod:`cnnav.p3at.emulator`: an ARCOS / MobileSim emulator backed by the simulated world;
- :func:`open_robot`: the factory the phase commands use (``--robot p3at|mobilesim``);
- :func:`check_lines`: what ``cnnav robot check`` prints.

Importing this package loads nothing heavy; the modules are imported on use.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from cnnav.errors import CnnavError

if TYPE_CHECKING:
    from cnnav.arena import Arena
    from cnnav.config import ExperimentConfig
    from cnnav.p3at.link import P3atLink
    from cnnav.p3at.robot import P3atRobot

KINDS = ("p3at", "mobilesim")


def open_link(
    kind: str,
    config: ExperimentConfig,
    *,
    port: str | None = None,
    baud: int = 9600,
    host: str | None = None,
) -> P3atLink:
    """Connect, handshake and open: ``kind`` "p3at" over the serial ``port`` at ``baud``, or
    "mobilesim" over TCP to ``host`` ("HOST[:PORT]", default 127.0.0.1 and ``link.tcp_port``).
    Raises :class:`~cnnav.p3at.link.LinkError` (a CnnavError) with one line on failure."""
    from cnnav.p3at.link import P3atLink

    n = len(config.robot.sonar.ring)
    if kind == "p3at":
        if host is not None:
            raise CnnavError("--host is for --robot mobilesim; the P3-AT takes --port")
        if not port:
            raise CnnavError("--robot p3at needs --port (e.g. --port /dev/ttyUSB0)")
        return P3atLink.serial(port, baud, config.link, n_sonars=n)
    if kind == "mobilesim":
        if port is not None:
            raise CnnavError("--port is for --robot p3at; MobileSim takes --host HOST[:PORT]")
        return P3atLink.tcp(host or "127.0.0.1", config.link, n_sonars=n)
    raise CnnavError(f"unknown robot {kind!r}: expected one of {', '.join(KINDS)}")


def open_robot(
    kind: str,
    config: ExperimentConfig,
    arena: Arena,
    *,
    port: str | None = None,
    baud: int = 9600,
    host: str | None = None,
) -> P3atRobot:
    """A connected :class:`~cnnav.p3at.robot.P3atRobot`: ``kind`` "p3at" (serial ``port`` at
    ``baud``) or "mobilesim" (TCP ``host``, "HOST[:PORT]"). Close it (or use ``with``): that
    stops the robot, disables the motors and closes the session."""
    from cnnav.p3at.robot import P3atRobot

    link = open_link(kind, config, port=port, baud=baud, host=host)
    try:
        return P3atRobot(config, arena, link, simulator=kind == "mobilesim")
    except BaseException:
        link.close()
        raise


def check_lines(
    config: ExperimentConfig,
    *,
    port: str | None = None,
    baud: int = 9600,
    host: str | None = None,
) -> list[str]:
    """``cnnav robot check``: connect, report name, class, subclass, battery, motor and sonar
    state, the motion limits an action is planned with (the robot's CONFIG packet, the
    config's overrides) and every sonar range, disconnect (STOP, ENABLE 0, CLOSE)."""
    import time

    if (port is None) == (host is None):
        raise CnnavError(
            "give exactly one of --port DEVICE (P3-AT) and --host HOST[:PORT] (MobileSim)"
        )
    kind = "p3at" if port is not None else "mobilesim"
    with open_link(kind, config, port=port, baud=baud, host=host) as link:
        info = link.info
        st = link.latest()
        deadline = time.monotonic() + max(1.0, config.link.sonar_fresh_s)
        while min(st.sonar_seen) == 0 and time.monotonic() < deadline:
            st = (link.wait_new(st.count, 0.5) or [st])[-1]
        sip = st.sip
        ranges = "  ".join(
            f"{i}: {'-' if mm is None else f'{mm / 1000:.3f}'}" for i, mm in enumerate(st.sonar_mm)
        )
        lines = [
            f"connected to {link.where}",
            f"name: {info.name}   class: {info.robot_class}   subclass: {info.subclass} "
            f"(DistConvFactor {info.dist_conv})",
            f"battery: {sip.battery_v:.1f} V",
            f"motors: {'enabled' if sip.motors_on else 'disabled'}   "
            f"sonar: {'on' if sip.sonar_on else 'off'}",
            f"motion limits: {link.limits.describe()}",
            f"sonar ranges [m]: {ranges}",
        ]
    lines.append("disconnected (STOP, ENABLE 0, CLOSE sent)")
    return lines


__all__ = ["KINDS", "check_lines", "open_link", "open_robot"]
