"""The link to a P3-AT: a serial port (pyserial) or a TCP socket (MobileSim), the handshake, a
reader thread keeping the latest state, the keep-alive, and the safe shutdown (SPEC §9).

Lifecycle::

    link = P3atLink.tcp("127.0.0.1:8101", config.link)   # or P3atLink.serial("/dev/ttyUSB0", 9600, ...)
    #  SYNC0 -> SYNC1 -> SYNC2 (each answered by the same number; a SIP during sync means the
    #  robot is still open from before: CLOSE and start again), then OPEN, ENABLE 1, SONAR 1,
    #  CONFIG (the robot's motion limits: link.limits), SETV, SETRV (and SETA / SETRA for the
    #  accelerations the config sets); a reader thread integrates odometry and keeps the last
    #  range of every sonar;
    #  a keep-alive thread sends PULSE whenever nothing was sent for ``pulse_s``.
    with link:
        link.send(codec.vel_cmd(200))
        state = link.wait_new(link.latest().count, timeout=1.0)
    #  close(): STOP, ENABLE 0, CLOSE, then the threads and the port.

The robot is never left moving: :meth:`P3atLink.close` runs on leaving the ``with`` block
(normal exit, an exception, Ctrl-C), from ``atexit`` for links still open at interpreter exit,
and is idempotent. A lost link (no SIP for ``sip_timeout_s``, the socket closed, a serial
error) sends STOP, ENABLE 0, CLOSE (best effort), closes the connection -- MobileSim stops a
robot whose client disconnects, though it only warns when the client goes silent -- and
stops the keep-alive, so a robot's own watchdog stops it within ~2 s even if nothing sent on
loss arrives; every later call raises :class:`LinkLostError`.
"""

from __future__ import annotations

import atexit
import contextlib
import logging
import os
import select
import socket
import threading
import time
import weakref
from abc import ABC, abstractmethod
from collections import deque
from dataclasses import dataclass

from cnnav.config import BAUD_RATES, LinkConfig
from cnnav.errors import CnnavError
from cnnav.p3at import codec
from cnnav.p3at.motion import MotionLimits, resolve_limits, setting_commands

log = logging.getLogger(__name__)

HISTORY = 64  # SIP states kept for consumers that poll slower than the SIP rate
#: what ends a session: the robot stopped, its motors off, the session closed
FINAL = (codec.stop_cmd(), codec.enable_cmd(False), codec.close_cmd())
CONFIG_WAIT_S = 0.5  # wait this long for the CONFIG packet at open [s]


class LinkError(CnnavError):
    """The robot cannot be reached or does not complete the handshake."""


class LinkLostError(LinkError):
    """The link was lost during a run (no SIP, socket closed, serial error). The robot's own
    watchdog stops it; what was done before is still readable and ``close()`` still works."""


# --------------------------------------------------------------------------- transports
class Transport(ABC):
    """A byte stream to the robot."""

    where: str  # for messages: "127.0.0.1:8101", "/dev/ttyUSB0 at 9600 baud"

    @abstractmethod
    def write(self, data: bytes) -> None: ...

    @abstractmethod
    def read(self, timeout: float) -> bytes:
        """Bytes available within ``timeout`` [s] (b"" if none); LinkLostError if closed."""

    @abstractmethod
    def close(self) -> None: ...

    @abstractmethod
    def discard_input(self) -> None:
        """Throw away whatever is waiting (stale bytes from an earlier session)."""


class TcpTransport(Transport):
    """TCP to MobileSim (or ``cnnav emulate --tcp``)."""

    def __init__(self, host: str, port: int, timeout_s: float):
        self.where = f"{host}:{port}"
        try:
            self._sock = socket.create_connection((host, port), timeout=timeout_s)
        except ConnectionRefusedError:
            raise LinkError(
                f"cannot connect to {self.where}: connection refused (is MobileSim or "
                f"'cnnav emulate --tcp {port}' running?)"
            ) from None
        except TimeoutError:
            raise LinkError(f"cannot connect to {self.where}: no answer in {timeout_s} s") from None
        except OSError as exc:
            raise LinkError(f"cannot connect to {self.where}: {exc.strerror or exc}") from None
        self._sock.settimeout(None)
        self._sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)

    def write(self, data: bytes) -> None:
        try:
            self._sock.sendall(data)
        except OSError as exc:
            raise LinkLostError(f"{self.where}: cannot send: {exc.strerror or exc}") from None

    def read(self, timeout: float) -> bytes:
        try:
            ready, _, _ = select.select([self._sock], [], [], timeout)
            if not ready:
                return b""
            data = self._sock.recv(4096)
        except (OSError, ValueError) as exc:
            raise LinkLostError(f"{self.where}: connection error: {exc}") from None
        if not data:
            raise LinkLostError(f"{self.where}: connection closed by the robot")
        return data

    def discard_input(self) -> None:
        with contextlib.suppress(OSError, ValueError):
            while select.select([self._sock], [], [], 0)[0] and self._sock.recv(4096):
                pass

    def close(self) -> None:
        with contextlib.suppress(OSError):
            self._sock.shutdown(socket.SHUT_RDWR)
        self._sock.close()


class SerialTransport(Transport):
    """A serial port (8N1) through pyserial: the robot's, a USB adapter, or a pty."""

    def __init__(self, port: str, baud: int):
        import serial  # pyserial

        self.where = f"{port} at {baud} baud"
        self._error = serial.SerialException
        try:
            self._ser = serial.Serial(
                port,
                baudrate=baud,
                bytesize=8,
                parity="N",
                stopbits=1,
                timeout=0.05,
                write_timeout=2.0,
            )
        except (serial.SerialException, ValueError, OSError) as exc:
            errno = getattr(exc, "errno", None)
            why = os.strerror(errno) if isinstance(errno, int) else str(exc)
            raise LinkError(f"cannot open serial port {port}: {why}") from None

    def write(self, data: bytes) -> None:
        try:
            self._ser.write(data)
        except (self._error, OSError) as exc:
            raise LinkLostError(f"{self.where}: serial error: {exc}") from None

    def read(self, timeout: float) -> bytes:
        deadline = time.monotonic() + timeout
        try:
            while True:
                data = self._ser.read(self._ser.in_waiting or 1)
                if data or time.monotonic() >= deadline:
                    return data
        except (self._error, OSError, TypeError) as exc:
            raise LinkLostError(f"{self.where}: serial error: {exc}") from None

    def discard_input(self) -> None:
        with contextlib.suppress(self._error, OSError):
            self._ser.reset_input_buffer()

    def flush(self) -> None:
        with contextlib.suppress(self._error, OSError):
            self._ser.flush()

    def close(self) -> None:
        with contextlib.suppress(self._error, OSError):
            self._ser.close()


def parse_host(host: str, default_port: int) -> tuple[str, int]:
    """``"host:port"`` or ``"host"`` -> (host, port)."""
    name, sep, port = host.rpartition(":")
    if not sep:
        return host, default_port
    try:
        number = int(port)
    except ValueError:
        raise LinkError(f"--host {host!r}: expected HOST or HOST:PORT") from None
    if not 0 < number < 65536:
        raise LinkError(f"--host {host!r}: port {number} is not in 1..65535")
    return name.strip("[]") or "127.0.0.1", number


# --------------------------------------------------------------------------- handshake
@dataclass(frozen=True, slots=True)
class RobotInfo:
    """Who answered SYNC2, and the distance factor that follows from its subclass."""

    name: str
    robot_class: str
    subclass: str
    dist_conv: float  # DistConvFactor [mm / count]
    diff_conv: float = codec.DIFF_CONV["p3at"]  # DiffConvFactor [rad/s per mm/s]


def _frames(transport: Transport, receiver: codec.Receiver, timeout: float) -> list[bytes]:
    """Packet data read within ``timeout`` [s]; when nothing arrives, a half packet held by
    the receiver is given up (:meth:`codec.Receiver.idle`): packets arrive whole."""
    chunk = transport.read(timeout)
    if chunk:
        return receiver.feed(chunk)
    return receiver.idle() if receiver.pending else []


def _packets(transport: Transport, receiver: codec.Receiver, timeout: float):
    """Yield decoded packets arriving within ``timeout`` [s]; malformed ones are skipped."""
    deadline = time.monotonic() + timeout
    while (left := deadline - time.monotonic()) > 0:
        for data in _frames(transport, receiver, min(left, 0.1)):
            try:
                yield codec.decode(data)
            except codec.DecodeError as exc:
                log.debug("ignored a malformed packet: %s", exc)


def handshake(transport: Transport, cfg: LinkConfig) -> codec.SyncReply:
    """SYNC0 -> SYNC1 -> SYNC2, each answered by the same number; returns SYNC2's reply.

    A SIP during sync means the robot is still open from an earlier session: send CLOSE, let
    it settle, start again. Each SYNC waits ``sync_timeout_s``; after ``sync_tries`` failed
    attempts a :class:`LinkError` says which SYNC got no answer.
    """
    try:
        return _handshake(transport, cfg)
    except LinkLostError:
        if not isinstance(transport, TcpTransport):
            raise
        raise LinkError(
            f"{transport.where}: the other end closed the connection during the handshake (a "
            "server busy with another client, or not a P3-AT / MobileSim)"
        ) from None


def _handshake(transport: Transport, cfg: LinkConfig) -> codec.SyncReply:
    receiver = codec.Receiver()
    transport.discard_input()
    tries = closes = 0
    step = 0
    while True:
        transport.write(codec.sync_cmd(step))
        answered = still_open = False
        for pkt in _packets(transport, receiver, cfg.sync_timeout_s):
            if isinstance(pkt, codec.Sip):
                still_open = True
                break
            if isinstance(pkt, codec.SyncReply) and pkt.number == step:
                answered = True
                break
        if still_open:
            closes += 1
            if closes > cfg.sync_tries:
                raise LinkError(f"{transport.where}: the robot keeps sending SIPs after CLOSE")
            log.info("%s: robot still open from before: CLOSE and sync again", transport.where)
            transport.write(codec.close_cmd())
            for _ in _packets(transport, receiver, 0.3):  # drain the last SIPs
                pass
            step = 0
            continue
        if answered:
            if step == 2:
                return pkt
            step += 1
            continue
        tries += 1
        if tries >= cfg.sync_tries:
            raise LinkError(
                f"{transport.where}: no answer to SYNC{step} after {tries} tries of "
                f"{cfg.sync_timeout_s} s (is the robot on, the port or host right, the baud "
                "rate right?)"
            )
        step = 0


# --------------------------------------------------------------------------- state
@dataclass(frozen=True, slots=True)
class LinkState:
    """What the reader knows after one SIP.

    ``count``: SIPs since OPEN (1 = the first); ``time_s``: its arrival (``time.monotonic``)
    [s]; ``sip``: the packet; ``odometry``: integrated since the first SIP (controller frame);
    ``sonar_mm``: the last range of each ring sonar [mm] (None: never reported);
    ``sonar_seen``: the ``count`` of the SIP that last reported each one (0: never);
    ``omega_deg_s``: the rotational velocity of the wheel speeds [deg/s, CCW].
    """

    count: int
    time_s: float
    sip: codec.Sip
    odometry: codec.Odometry
    sonar_mm: tuple[int | None, ...]
    sonar_seen: tuple[int, ...]
    omega_deg_s: float = 0.0

    @property
    def still_mm_s(self) -> float:
        """The faster wheel's speed [mm/s]."""
        return max(abs(self.sip.l_vel), abs(self.sip.r_vel))

    @property
    def v_mm_s(self) -> float:
        """The translational velocity: the wheels' mean [mm/s]."""
        return (self.sip.l_vel + self.sip.r_vel) / 2.0


_open_links: weakref.WeakSet[P3atLink] = weakref.WeakSet()


@atexit.register
def _close_open_links() -> None:  # pragma: no cover - runs at interpreter exit
    for link in list(_open_links):
        with contextlib.suppress(Exception):
            link.close()


class P3atLink:
    """An open session with a P3-AT or MobileSim (see the module docstring).

    Build it with :meth:`tcp` or :meth:`serial`; they connect, handshake and open. ``info``
    names the robot; :meth:`latest` / :meth:`wait_new` give the reader's state;
    :meth:`send` sends a command packet; :meth:`take_bumps` returns (and clears) the STALL /
    BUMPERS bits seen in every SIP since the last call; :meth:`sim_stat` asks MobileSim for the
    true pose. ``robot_motion``: the limits the robot's CONFIG packet reported (None: no
    CONFIG); ``limits``: what an action is planned with (:func:`~cnnav.p3at.motion.
    resolve_limits`).
    """

    def __init__(self, transport: Transport, cfg: LinkConfig, *, n_sonars: int = 8):
        self.cfg = cfg
        self.where = transport.where
        self._t = transport
        self._n = n_sonars
        self._cond = threading.Condition()
        self._send_lock = threading.Lock()
        self._close_packet = codec.close_cmd()
        self._close_sent = False  # the session's final CLOSE went out: send nothing more
        self._history: deque[LinkState] = deque(maxlen=HISTORY)
        self._bumps = 0
        self._sim_stat: tuple[int, codec.SimStat] | None = None
        self._sim_stat_n = 0
        self._config: codec.ConfigPacket | None = None
        self.robot_motion: codec.RobotMotion | None = None
        self.sip_period_s = cfg.cycle_s  # wall time between SIPs (an emulator may run faster)
        self.limits: MotionLimits = resolve_limits(cfg, None)
        self._lost: LinkLostError | None = None
        self._closed = False
        self._opened = False
        self._stop = threading.Event()
        self._last_send = time.monotonic()
        self._threads: list[threading.Thread] = []
        try:
            reply = handshake(transport, cfg)
            self.info = self._robot_info(reply)
        except BaseException:
            transport.close()
            raise
        try:
            self._open()
        except BaseException:
            self.close()
            raise

    # ------------------------------------------------------------------ construction
    @classmethod
    def tcp(cls, host: str, cfg: LinkConfig, *, n_sonars: int = 8) -> P3atLink:
        """Connect to MobileSim at ``host`` (``"HOST[:PORT]"``, default port ``tcp_port``)."""
        name, port = parse_host(host, cfg.tcp_port)
        return cls(TcpTransport(name, port, cfg.connect_timeout_s), cfg, n_sonars=n_sonars)

    @classmethod
    def serial(cls, port: str, baud: int, cfg: LinkConfig, *, n_sonars: int = 8) -> P3atLink:
        """Open the robot's serial port at ``baud``; with ``cfg.baud_search``, if it does not
        answer there, try the other standard rates."""
        rates = [baud] + ([b for b in BAUD_RATES if b != baud] if cfg.baud_search else [])
        first: LinkError | None = None
        for rate in rates:
            transport = SerialTransport(port, rate)
            try:
                return cls(transport, cfg, n_sonars=n_sonars)
            except LinkLostError:
                raise
            except LinkError as exc:
                first = first or exc
                log.info("%s: %s", transport.where, exc)
        if len(rates) > 1:
            tried = ", ".join(str(r) for r in rates)
            raise LinkError(f"{port}: no answer to SYNC0 at any of {tried} baud")
        raise first

    def _robot_info(self, reply: codec.SyncReply) -> RobotInfo:
        name = reply.name or "?"
        klass = reply.robot_class or "?"
        sub = reply.subclass or "?"
        if self.cfg.dist_conv is not None:
            conv = self.cfg.dist_conv
        else:
            try:
                conv = codec.dist_conv_factor(sub)
            except KeyError:
                known = ", ".join(f"{k} ({v})" for k, v in codec.DIST_CONV.items())
                raise LinkError(
                    f"{self.where}: robot subclass {sub!r} has no known DistConvFactor "
                    f"(cnnav knows {known}); set link.dist_conv"
                ) from None
        return RobotInfo(name, klass, sub, conv, codec.DIFF_CONV.get(sub.strip().lower(),
                                                                     codec.DIFF_CONV["p3at"]))

    def _open(self) -> None:
        t = self._t
        t.write(codec.open_cmd())
        self._opened = True
        _open_links.add(self)
        self._last_sip = time.monotonic()
        self._spawn(self._reader, "p3at-reader")
        self._spawn(self._keepalive, "p3at-pulse")
        self.send(codec.enable_cmd(True))
        self.send(codec.sonar_cmd(True))
        try:
            reported = self.config_packet(CONFIG_WAIT_S)
            self.robot_motion = reported.motion if reported is not None else None
            self.limits = resolve_limits(self.cfg, self.robot_motion,
                                         serial=isinstance(self._t, SerialTransport))
            for packet in setting_commands(self.cfg, self.limits):
                self.send(packet)
            first = self.wait_new(0, self.cfg.sip_timeout_s + 0.5)
        except LinkLostError as exc:
            raise LinkError(
                f"{self.where}: the robot answered SYNC but, after OPEN: {exc}"
            ) from None
        if not first:
            raise LinkError(f"{self.where}: the robot answered SYNC but sent no SIP after OPEN")

    def _spawn(self, fn, name: str) -> None:
        th = threading.Thread(target=fn, name=name, daemon=True)
        self._threads.append(th)
        th.start()

    # ------------------------------------------------------------------ threads
    def _reader(self) -> None:
        receiver = codec.Receiver()
        odo: codec.Odometry | None = None
        sonar: list[int | None] = [None] * self._n
        seen = [0] * self._n
        count = 0
        try:
            while not self._stop.is_set():
                frames = _frames(self._t, receiver, 0.1)
                now = time.monotonic()
                for data in frames:
                    try:
                        pkt = codec.decode(data)
                    except codec.DecodeError as exc:
                        log.debug("%s: ignored a malformed packet: %s", self.where, exc)
                        continue
                    if isinstance(pkt, codec.Sip):
                        count += 1
                        odo = codec.odometry_step(odo, pkt, self.info.dist_conv)
                        for num, rng in pkt.sonars:
                            if 0 <= num < self._n:
                                sonar[num] = rng
                                seen[num] = count
                        omega = codec.rot_vel_deg_s(pkt, self.info.diff_conv)
                        state = LinkState(count, now, pkt, odo, tuple(sonar), tuple(seen), omega)
                        if count > 1:  # a running mean of the wall time between two SIPs
                            gap = now - self._last_sip
                            self.sip_period_s += (min(gap, 1.0) - self.sip_period_s) / 16.0
                        with self._cond:
                            self._history.append(state)
                            self._bumps |= pkt.stall_bumpers
                            self._last_sip = now
                            self._cond.notify_all()
                    elif isinstance(pkt, codec.SimStat):
                        with self._cond:
                            self._sim_stat_n += 1
                            self._sim_stat = (self._sim_stat_n, pkt)
                            self._cond.notify_all()
                    elif isinstance(pkt, codec.ConfigPacket):
                        with self._cond:
                            self._config = pkt
                            self._cond.notify_all()
                if now - self._last_sip > self.cfg.sip_timeout_s:
                    self._lose(
                        f"{self.where}: no SIP for {now - self._last_sip:.1f} s "
                        f"(limit link.sip_timeout_s = {self.cfg.sip_timeout_s} s)"
                    )
                    return
        except LinkLostError as exc:
            if not self._stop.is_set():
                self._lose(str(exc))

    def _keepalive(self) -> None:
        period = self.cfg.pulse_s
        while not self._stop.wait(period / 4):
            if self._lost is not None:
                return
            if time.monotonic() - self._last_send >= period:
                try:
                    self.send(codec.pulse_cmd())
                except LinkError:  # lost, or the session ended
                    return

    def _lose(self, reason: str) -> None:
        """Mark the link lost, stop the keep-alive, try to stop the robot, wake every waiter."""
        with self._cond:
            if self._lost is not None or self._closed:
                return
            self._lost = LinkLostError(f"link lost: {reason}")
            self._cond.notify_all()
        if self._close_sent:  # the session was ended (halt): the robot hanging up is no loss
            return
        log.warning("%s", self._lost)
        # STOP, ENABLE 0, CLOSE in case the robot still hears, then hang up: MobileSim only
        # warns when its client goes silent but stops a robot whose client disconnects
        self._best_effort(*FINAL)
        self._t.close()

    # ------------------------------------------------------------------ use
    @property
    def closed(self) -> bool:
        return self._closed

    @property
    def lost(self) -> LinkLostError | None:
        return self._lost

    def _raise_lost(self) -> None:
        if self._lost is not None:
            raise LinkLostError(*self._lost.problems)

    def check(self) -> None:
        """Raise LinkLostError if the link is lost, LinkError if it is closed."""
        self._raise_lost()
        if self._closed:
            raise LinkError(f"{self.where}: the link is closed")

    def send(self, packet: bytes) -> None:
        """Send one command packet (thread-safe); LinkLostError if the link is lost."""
        self.check()
        if self._close_sent:
            raise LinkLostError(f"{self.where}: the session was ended (STOP, ENABLE 0, CLOSE sent)")
        try:
            with self._send_lock:
                self._t.write(packet)
                self._last_send = time.monotonic()
        except LinkLostError as exc:
            self._lose(str(exc))
            self.check()
            raise

    def latest(self) -> LinkState:
        """The newest state; LinkLostError if the link is lost."""
        with self._cond:
            self.check()
            if not self._history:
                raise LinkError(f"{self.where}: no SIP yet")
            return self._history[-1]

    def wait_new(self, after: int, timeout: float) -> list[LinkState]:
        """Every kept state with ``count > after``, waiting up to ``timeout`` [s] for the first
        one (empty list on timeout); LinkLostError if the link is (or gets) lost."""
        deadline = time.monotonic() + timeout
        with self._cond:
            while True:
                self.check()
                if self._history and self._history[-1].count > after:
                    return [s for s in self._history if s.count > after]
                left = deadline - time.monotonic()
                if left <= 0:
                    return []
                self._cond.wait(min(left, 0.1))

    def take_bumps(self) -> int:
        """STALL / BUMPERS bits ORed over every SIP since the last call."""
        with self._cond:
            bits, self._bumps = self._bumps, 0
            return bits

    def sim_stat(self, timeout: float = 0.5) -> codec.SimStat | None:
        """Ask MobileSim for its true pose; None if no SIM_STAT arrives within ``timeout``."""
        with self._cond:
            before = self._sim_stat_n
        self.send(codec.sim_stat_cmd())
        deadline = time.monotonic() + timeout
        with self._cond:
            while self._sim_stat_n == before:
                self.check()
                left = deadline - time.monotonic()
                if left <= 0:
                    return None
                self._cond.wait(min(left, 0.1))
            return self._sim_stat[1]

    def config_packet(self, timeout: float = 0.5) -> codec.ConfigPacket | None:
        """Ask for the CONFIG packet; None if none arrives within ``timeout`` [s]."""
        with self._cond:
            self._config = None
        self.send(codec.config_cmd())
        deadline = time.monotonic() + timeout
        with self._cond:
            while self._config is None:
                self.check()
                left = deadline - time.monotonic()
                if left <= 0:
                    return None
                self._cond.wait(min(left, 0.1))
            return self._config

    def stop_motion(self) -> None:
        """Best-effort STOP (never raises): for exception paths."""
        self._best_effort(codec.stop_cmd())

    def _best_effort(self, *packets: bytes) -> None:
        """Send ``packets`` as one uninterrupted sequence (the send lock is held throughout, so
        the reader's stop on a lost link and close()'s STOP, ENABLE 0, CLOSE never
        interleave), and nothing once CLOSE has been sent. Never raises."""
        with self._send_lock:
            self._write_final(packets)

    def _write_final(self, packets: tuple[bytes, ...]) -> None:
        """:meth:`_best_effort`'s writes, the send lock held."""
        if self._close_sent:
            return
        for p in packets:
            try:
                self._t.write(p)
                self._last_send = time.monotonic()
            except Exception:  # noqa: BLE001 - shutting down: the robot's watchdog is the backstop
                return
            if p == self._close_packet:
                self._close_sent = True
        if isinstance(self._t, SerialTransport):
            self._t.flush()

    def halt(self) -> None:
        """STOP, ENABLE 0, CLOSE at once, for a signal handler in the thread that may be
        sending: it never waits on the send lock (held by the interrupted thread, a helper
        thread sends them as soon as that send is done). Never raises; the session is over
        (later sends raise LinkLostError); :meth:`close` still releases the rest."""
        if self._send_lock.acquire(blocking=False):
            try:
                self._write_final(FINAL)
            finally:
                self._send_lock.release()
        elif self._opened:
            threading.Thread(target=self._best_effort, args=FINAL, daemon=True).start()

    # ------------------------------------------------------------------ shutdown
    def close(self) -> None:
        """STOP, ENABLE 0, CLOSE; then end the threads and release the port. Idempotent,
        never raises; also runs at interpreter exit for links left open."""
        with self._cond:
            if self._closed:
                return
            self._closed = True
            self._cond.notify_all()
        self._stop.set()
        for th in self._threads:
            if th.name == "p3at-pulse" and th is not threading.current_thread():
                th.join(timeout=1.0)
        if self._opened:
            self._best_effort(*FINAL)
        for th in self._threads:
            if th is not threading.current_thread():
                th.join(timeout=1.0)
        self._t.close()
        _open_links.discard(self)

    def __enter__(self) -> P3atLink:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
