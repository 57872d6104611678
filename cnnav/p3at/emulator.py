"""The P3-AT emulator: an ARCOS / MobileSim robot (:class:`~cnnav.p3at.arcos.ArcosController`,
backed by the pymunk world of the simulator) served over TCP or a pty, in a thread.

Profiles (:data:`~cnnav.p3at.profiles.PROFILES`, ``profile=``): "mobilesim" behaves as AMRISim
(MobileSim's maintained fork) was measured to (issues 13 and 25: its P3-AT's speeds,
accelerations and command lag, Stage's kinematic contacts, one ray per sonar, 16 sonars and 16
filled trailing bytes in every SIP, subclass "p3at", proportional MOVE / HEAD, THPOS in whole
degrees, SIM_STAT only with argument 1 or 2 and answered after ~80 ms, a watchdog that only
warns, CLOSE closing the connection, a robot of its own at home for every client, a silent
client let go after 60 s); "arcos" as a P3-AT's firmware (subclass "p3at-sh", 3 sonars per
SIP, the 2 s watchdog stops the motors, bumper bits, no SIM_* commands, the session survives a
disconnect, one client at a time). Transports: TCP (``serve_tcp``, 127.0.0.1 only; default
profile mobilesim) or a pty (``serve_pty``; default profile arcos).

Time: every tick advances the world by ``sip_s`` of simulated time; ticks come every
``sip_s / speed`` seconds of wall time (``speed`` 1 = real time).
"""

from __future__ import annotations

import contextlib
import logging
import os
import select
import socket
import threading
import time
import tty
from dataclasses import dataclass, replace

from cnnav.arena import Arena
from cnnav.config import ExperimentConfig
from cnnav.p3at import codec
from cnnav.p3at.arcos import ArcosController, EmulatorState
from cnnav.p3at.profiles import PROFILES, profile_named
from cnnav.robot.interface import Pose

log = logging.getLogger(__name__)

__all__ = ["Emulator", "EmulatorState", "run_emulator"]


@dataclass(eq=False)
class _Client:
    """One TCP client: its socket, its robot and what it sent last."""

    conn: socket.socket
    ctl: ArcosController
    rx: codec.Receiver
    heard: float


class Emulator:
    """The emulator server: :class:`ArcosController` robots behind TCP or a pty, in a thread.

    ``serve_tcp(port=0) -> port`` (127.0.0.1 only; 0 picks a free port) and ``serve_pty() ->
    slave path`` start serving and return at once; ``stop()`` ends it (idempotent); ``wait()``
    blocks until it ends. ``snapshot(i)`` tells what robot ``i`` is doing (0: the first
    client's; ``robots`` how many there are); ``pause_sips()`` silences the SIPs, ``deafen()``
    ignores what the clients send and ``drop_client()`` closes the TCP connections (to test
    lost links).

    TCP serves the profile's ``clients`` at once, each with a robot of its own, at the start
    pose (MobileSim's; the robots do not see each other); one more is accepted and
    disconnected at once (its link says the emulator is busy) instead of waiting unanswered.
    A client that sends nothing for ``idle_s`` [s of simulated time] (default the profile's:
    AMRISim lets a client go after 60 s) is disconnected.

    Parameters: ``profile`` ("mobilesim" or "arcos", see :data:`PROFILES`; default mobilesim
    over TCP, arcos over a pty), ``speed`` (simulated / wall time, 1 = real time),
    ``start_pose`` (default the arena's start), ``start_open`` (the robot is still open from
    an earlier session when the first client arrives), ``watchdog_s`` [s], ``sip_s`` [s],
    ``count_offset`` (added to XPOS / YPOS counts, to exercise the 15-bit wrap), ``seed``
    (sonar noise, command lags), and overrides of the mode's ``subclass``, ``sonars_per_sip``
    and ``simulator``.
    """

    def __init__(
        self,
        config: ExperimentConfig,
        arena: Arena,
        *,
        profile: str | None = None,
        speed: float = 1.0,
        start_pose: Pose | None = None,
        start_open: bool = False,
        watchdog_s: float = 2.0,
        idle_s: float | None = None,
        sip_s: float = 0.1,
        count_offset: int = 0,
        seed: int = 0,
        subclass: str | None = None,
        sonars_per_sip: int | None = None,
        simulator: bool | None = None,
    ):
        if not 0.05 <= speed <= 100:
            raise ValueError(f"speed {speed} is not in [0.05, 100]")
        self.profile = None if profile is None else profile_named(profile)
        self.idle_s = idle_s
        self.config = config
        self.arena = arena
        self.speed = speed
        self.seed = seed
        self._kw = dict(
            start_pose=start_pose,
            start_open=start_open,
            watchdog_s=watchdog_s,
            sip_s=sip_s,
            count_offset=count_offset,
            speed=speed,
        )
        self._over = (subclass, sonars_per_sip, simulator)
        self.controllers: list[ArcosController] = []
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._fds: list[int] = []
        self._sockets: list[socket.socket] = []
        self._drop = False
        self._deaf = False
        self.refused = 0  # clients turned away while the robots were all taken
        self.address: str | None = None

    @property
    def controller(self) -> ArcosController | None:
        """The first robot (the first client's)."""
        return self.controllers[0] if self.controllers else None

    @property
    def robots(self) -> int:
        return len(self.controllers)

    # ------------------------------------------------------------------ start
    def _make(self, default: str) -> None:
        if self._thread is not None:
            raise RuntimeError("the emulator is already serving")
        s, k, sim = self._over
        prof = self.profile or PROFILES[default]
        prof = replace(
            prof,
            subclass=s or prof.subclass,
            sonars_per_sip=prof.sonars_per_sip if k is None else k,
            simulator=prof.simulator if sim is None else sim,
        )
        self.profile = prof
        if self.idle_s is None:
            self.idle_s = prof.idle_s
        self._new_robot()

    def _new_robot(self) -> ArcosController:
        """Another robot at the start pose (robot ``i`` draws from seed ``seed + i``)."""
        i = len(self.controllers)
        kw = self._kw if i == 0 else {**self._kw, "start_open": False}
        ctl = ArcosController(self.config, self.arena, profile=self.profile,
                              seed=self.seed + i, **kw)
        self.controllers.append(ctl)
        return ctl

    def serve_tcp(self, port: int = 0) -> int:
        """Listen on 127.0.0.1:``port`` (MobileSim mode) in a thread; returns the bound port."""
        self._make("mobilesim")
        lsock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        lsock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            lsock.bind(("127.0.0.1", port))
        except OSError:
            lsock.close()
            raise
        lsock.listen(4)
        self._sockets.append(lsock)
        bound = lsock.getsockname()[1]
        self.address = f"127.0.0.1:{bound}"
        self._start(self._serve_tcp, lsock)
        return bound

    def serve_pty(self) -> str:
        """Create a pseudo-terminal (robot mode) and serve on its master; returns the slave's
        path, for ``--port``."""
        self._make("arcos")
        master, slave = os.openpty()
        tty.setraw(slave)
        os.set_blocking(master, False)
        self._fds += [master, slave]
        self.address = os.ttyname(slave)
        self._start(self._serve_pty, master)
        return self.address

    def _start(self, fn, arg) -> None:
        self._thread = threading.Thread(target=fn, args=(arg,), name="p3at-emulator", daemon=True)
        self._thread.start()

    # ------------------------------------------------------------------ loops
    def _period(self) -> float:
        return self.controller.sip_s / self.speed

    def _accept(self, lsock: socket.socket, clients: list[_Client], now: float) -> None:
        new, _ = lsock.accept()
        taken = {id(c.ctl) for c in clients}
        free = [ctl for ctl in self.controllers if id(ctl) not in taken]
        if not free and len(clients) >= self.profile.clients:  # say so at once, not never
            self.refused += 1
            new.close()
            return
        new.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        with self._lock:
            ctl = free[0] if free else self._new_robot()
            ctl.connect(now)
        clients.append(_Client(new, ctl, codec.Receiver(), now))

    def _serve_tcp(self, lsock: socket.socket) -> None:
        clients: list[_Client] = []
        period = self._period()
        next_tick = time.monotonic() + period

        def drop(c: _Client) -> None:
            with self._lock:
                c.ctl.disconnect()
            with contextlib.suppress(OSError):
                c.conn.close()
            if c in clients:
                clients.remove(c)

        def send(c: _Client, packets: list[bytes]) -> None:
            if packets and c in clients:
                try:
                    c.conn.sendall(b"".join(packets))
                except OSError:
                    drop(c)

        try:
            while not self._stop.is_set():
                now = time.monotonic()
                wake = [next_tick, now + 0.05]
                with self._lock:
                    wake += [t for c in clients if (t := c.ctl.next_due(now)) is not None]
                wait = max(0.0, min(wake) - now)
                ready = select.select([lsock, *(c.conn for c in clients)], [], [], wait)[0]
                now = time.monotonic()
                if lsock in ready:
                    self._accept(lsock, clients, now)
                for c in [c for c in clients if c.conn in ready]:
                    self._receive(c, now, drop, send)
                dropping, self._drop = self._drop, False
                for c in list(clients):
                    silent = (now - c.heard) * self.speed  # simulated seconds
                    if dropping or silent > self.idle_s:
                        if not dropping:
                            log.warning("client silent for %.1f s: disconnected", silent)
                        drop(c)
                now = time.monotonic()
                for c in list(clients):
                    with self._lock:
                        out = c.ctl.due(now)
                    send(c, out)
                if now >= next_tick:
                    served = {id(c.ctl): c for c in clients}
                    for ctl in self.controllers:
                        with self._lock:
                            out = ctl.tick(now)
                        if id(ctl) in served:
                            send(served[id(ctl)], out)
                    next_tick = max(next_tick + period, now)
        finally:
            for c in list(clients):
                drop(c)
            lsock.close()

    def _receive(self, c: _Client, now: float, drop, send) -> None:
        try:
            data = c.conn.recv(4096)
        except OSError:
            data = b""
        if not data:
            drop(c)
            return
        if self._deaf:
            return
        c.heard = now
        for pkt in c.rx.feed(data):
            with self._lock:
                replies = c.ctl.handle(pkt, now)
            send(c, replies)
            if c.ctl.hangup:  # MobileSim after CLOSE
                drop(c)
                return

    def _serve_pty(self, master: int) -> None:
        ctl = self.controller
        with self._lock:
            ctl.connect(time.monotonic())  # the line is up (open from before with start_open)
        rx = codec.Receiver()
        period = self._period()
        next_tick = time.monotonic() + period

        def send(packets: list[bytes]) -> None:
            if packets:
                with contextlib.suppress(BlockingIOError, OSError):
                    os.write(master, b"".join(packets))  # nobody reading: dropped

        while not self._stop.is_set():
            wait = max(0.0, min(next_tick - time.monotonic(), 0.05))
            ready = select.select([master], [], [], wait)[0]
            now = time.monotonic()
            if ready:
                try:
                    data = os.read(master, 4096)
                except (BlockingIOError, OSError):
                    data = b""
                for pkt in rx.feed(data):
                    with self._lock:
                        replies = ctl.handle(pkt, now)
                    send(replies)
            now = time.monotonic()
            with self._lock:
                send(ctl.due(now))
            if now >= next_tick:
                with self._lock:
                    out = ctl.tick(now)
                send(out)
                next_tick = max(next_tick + period, now)

    # ------------------------------------------------------------------ control
    def snapshot(self, robot: int = 0) -> EmulatorState:
        if not self.controllers:
            raise RuntimeError("the emulator is not serving")
        with self._lock:
            return self.controllers[robot].snapshot()

    def pause_sips(self, paused: bool = True) -> None:
        """Stop (or resume) sending SIPs while staying connected: silent robots."""
        with self._lock:
            for ctl in self.controllers:
                ctl.sips_paused = paused

    def deafen(self, deaf: bool = True) -> None:
        """Ignore (or hear again) what the clients send: commands, STOP and CLOSE included."""
        self._deaf = deaf

    def drop_client(self) -> None:
        """Close the current TCP connections (the robot goes away)."""
        self._drop = True

    def wait(self, timeout: float | None = None) -> bool:
        """Block until the server ends (or ``timeout`` [s]); True if it has ended."""
        if self._thread is None:
            return True
        self._thread.join(timeout)
        return not self._thread.is_alive()

    def stop(self) -> None:
        """End serving, close the connections / pty; idempotent."""
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=2.0)
        for fd in self._fds:
            with contextlib.suppress(OSError):
                os.close(fd)
        self._fds.clear()

    def __enter__(self) -> Emulator:
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


def run_emulator(
    config: ExperimentConfig,
    arena: Arena,
    *,
    tcp: int | None = None,
    pty: bool = False,
    profile: str | None = None,
    speed: float = 1.0,
    start_pose: Pose | None = None,
    echo=print,
) -> None:
    """The ``cnnav emulate`` command: serve until Ctrl-C; ``echo`` prints the address.
    ``profile``: "mobilesim" or "arcos" (default: mobilesim over TCP, arcos over a pty)."""
    from cnnav.errors import CnnavError

    if (tcp is None) == (not pty):
        raise CnnavError("give exactly one of --tcp PORT and --pty")
    if tcp is not None and not 0 <= tcp <= 65535:
        raise CnnavError(f"--tcp {tcp}: a port is 0..65535 (0: any free port)")
    try:
        emu = Emulator(config, arena, profile=profile, speed=speed, start_pose=start_pose)
    except ValueError as exc:
        raise CnnavError(f"--profile / --speed: {exc}") from None
    with emu:
        if pty:
            where = emu.serve_pty()
            option = f"--port {where}"
        else:
            try:
                port = emu.serve_tcp(tcp)
            except OSError as exc:
                raise CnnavError(f"cannot listen on 127.0.0.1:{tcp}: {exc.strerror}") from None
            where = f"127.0.0.1:{port}"
            option = f"--host {where}"
        prof = emu.profile
        echo(
            f"emulated {prof.name} (subclass {prof.subclass}) on {where}: "
            f"cnnav robot check {option}"
        )
        try:
            while not emu.wait(0.5):
                pass
        except KeyboardInterrupt:
            echo("stopped")
