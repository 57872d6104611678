"""The P3-AT (ARCOS / AROS / P2OS, MobileSim) packet protocol as pure functions: no I/O.

Written from the protocol facts of SPEC §9 (the public implementations are GPL; none of their
code is used here).

Packet: ``0xFA 0xFB N data... CKhi CKlo`` with ``N = len(data) + 2``. The first data byte is the
command number (client -> robot) or the packet type (robot -> client). The checksum adds the
data bytes as big-endian 16-bit words (an odd last byte is XORed into the low byte), keeps 16
bits and is sent high byte first; every other multi-byte value is little-endian.

Contents:
  - :func:`checksum`, :func:`encode_packet`, :func:`int_arg`, :func:`str_arg`, :func:`command`
    and one encoder per command the controller uses (:func:`sync_cmd` ... :func:`sim_stat_cmd`);
  - :class:`Receiver`: a streaming de-framer (feed bytes, get packet payloads) that hunts for
    the header, checks length and checksum and resynchronises after garbage (and, through
    :meth:`Receiver.idle`, after a corrupted length byte when the line goes quiet);
  - decoders of what the robot sends: :class:`SyncReply`, :class:`Sip` (0x32 / 0x33),
    :class:`ConfigPacket` (0x20), :class:`SimStat` (0x62), via :func:`decode`; and the matching
    encoders of robot -> client packets (used by the emulator and the tests);
  - odometry: :func:`odometry_step` integrates the 15-bit XPOS / YPOS deltas with wrap-around.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np

HEADER = b"\xfa\xfb"
MAX_DATA = 253  # N is one byte and counts the two checksum bytes: len(data) <= 255 - 2
ARG_INT = 0x3B  # integer argument >= 0
ARG_NINT = 0x1B  # integer argument < 0 (magnitude follows)
ARG_STR = 0x2B  # string argument: length byte, then the characters


class Cmd(IntEnum):
    """Command numbers (first data byte of a client -> robot packet)."""

    SYNC0 = 0  # before OPEN; the same number is PULSE once open
    SYNC1 = 1  # ... and OPEN
    SYNC2 = 2  # ... and CLOSE
    PULSE = 0
    OPEN = 1
    CLOSE = 2
    ENABLE = 4
    SETA = 5  # > 0: translational acceleration, < 0: deceleration [mm/s^2]
    SETV = 6
    MOVE = 8
    SETRV = 10
    VEL = 11
    HEAD = 12
    DHEAD = 13
    CONFIG = 18
    RVEL = 21
    SETRA = 23  # > 0: rotational acceleration, < 0: deceleration [deg/s^2]
    SONAR = 28
    STOP = 29
    E_STOP = 55
    SIM_SET_POSE = 224
    SIM_RESET = 225
    SIM_STAT = 237


SIP_TYPES = frozenset({0x32, 0x33})  # standard server information packets
CONFIG_TYPE = 0x20
SIM_STAT_TYPE = 0x62

# P3-AT conversion factors (SPEC §9)
DIST_CONV = {"p3at": 0.465, "p3at-sh": 1.0}  # DistConvFactor [mm / count] by subclass
#: DiffConvFactor [rad/s per mm/s]: rotation = (R VEL - L VEL) / 2 x it (ARIA's P3-AT params)
DIFF_CONV = {"p3at": 0.0034, "p3at-sh": 0.0034}
ANGLE_CONV = 2.0 * math.pi / 4096.0  # THPOS unit [rad / count] (AngleConvFactor 0.001534)
XY_MASK = 0x7FFF  # XPOS / YPOS carry 15 bits
WRAP_JUMP = 0x1000  # a jump of more than this between two SIPs means the counter wrapped

# STALL/BUMPERS bits (SPEC §9)
LEFT_STALL = 0x0001
REAR_BUMPERS = 0x00FE  # bits 1-7
RIGHT_STALL = 0x0100
FRONT_BUMPERS = 0xFE00  # bits 9-15
# FLAGS bits
MOTORS_ON = 0x0001
SONAR_ARRAYS = 0x001E  # bits 1-4


class DecodeError(ValueError):
    """A packet that passed the checksum does not have the layout of its type."""


# --------------------------------------------------------------------------- framing
def checksum(data: bytes) -> int:
    """The 16-bit checksum of a packet's data bytes (SPEC §9)."""
    n = len(data)
    total = 0
    for i in range(0, n - 1, 2):
        total = (total + (data[i] << 8 | data[i + 1])) & 0xFFFF
    if n % 2:
        total ^= data[-1]
    return total


def encode_packet(data: bytes) -> bytes:
    """A whole packet (header, length, data, checksum) around ``data`` (1..253 bytes)."""
    if not 1 <= len(data) <= MAX_DATA:
        raise ValueError(f"packet data must be 1..{MAX_DATA} bytes, got {len(data)}")
    return HEADER + bytes([len(data) + 2]) + bytes(data) + checksum(data).to_bytes(2, "big")


def int_arg(value: int) -> bytes:
    """An integer argument: 0x3B (>= 0) or 0x1B (< 0), then |value| as uint16 LE."""
    value = int(value)
    if abs(value) > 0xFFFF:
        raise ValueError(f"integer argument {value} does not fit 16 bits")
    return bytes([ARG_INT if value >= 0 else ARG_NINT]) + abs(value).to_bytes(2, "little")


def str_arg(text: str | bytes) -> bytes:
    """A string argument: 0x2B, a length byte, the characters."""
    raw = text.encode("latin-1") if isinstance(text, str) else bytes(text)
    if len(raw) > MAX_DATA - 3:
        raise ValueError(f"string argument of {len(raw)} bytes is too long")
    return bytes([ARG_STR, len(raw)]) + raw


def command(number: int, arg: int | str | bytes | None = None) -> bytes:
    """The packet of command ``number`` with an integer, string or raw-bytes argument."""
    if not 0 <= number <= 255:
        raise ValueError(f"command number {number} is not a byte")
    if arg is None:
        body = b""
    elif isinstance(arg, bool | int):
        body = int_arg(int(arg))
    elif isinstance(arg, str):
        body = str_arg(arg)
    else:
        body = bytes(arg)
    return encode_packet(bytes([number]) + body)


# --------------------------------------------------------------------------- commands
def sync_cmd(n: int) -> bytes:
    """SYNC0 / SYNC1 / SYNC2 (``n`` = 0, 1, 2)."""
    if n not in (0, 1, 2):
        raise ValueError(f"SYNC{n} does not exist")
    return command(n)


def open_cmd() -> bytes:
    return command(Cmd.OPEN)


def close_cmd() -> bytes:
    return command(Cmd.CLOSE)


def pulse_cmd() -> bytes:
    """The keep-alive."""
    return command(Cmd.PULSE)


def enable_cmd(on: bool) -> bytes:
    """ENABLE 1 / 0: motors on / off."""
    return command(Cmd.ENABLE, 1 if on else 0)


def sonar_cmd(on: bool) -> bytes:
    """SONAR 1 / 0: every sonar array on / off."""
    return command(Cmd.SONAR, 1 if on else 0)


def setv_cmd(mm_s: int) -> bytes:
    """SETV: maximum translational speed [mm/s]."""
    return command(Cmd.SETV, mm_s)


def setrv_cmd(deg_s: int) -> bytes:
    """SETRV: maximum rotational speed [deg/s]."""
    return command(Cmd.SETRV, deg_s)


def seta_cmd(mm_s2: int, decel: bool = False) -> bytes:
    """SETA: translational acceleration (``decel``: deceleration) [mm/s^2]."""
    return command(Cmd.SETA, -abs(mm_s2) if decel else abs(mm_s2))


def setra_cmd(deg_s2: int, decel: bool = False) -> bytes:
    """SETRA: rotational acceleration (``decel``: deceleration) [deg/s^2]."""
    return command(Cmd.SETRA, -abs(deg_s2) if decel else abs(deg_s2))


def move_cmd(mm: int) -> bytes:
    """MOVE: translate by ``mm`` [mm] (negative: backwards)."""
    return command(Cmd.MOVE, mm)


def vel_cmd(mm_s: int) -> bytes:
    """VEL: translational velocity [mm/s]."""
    return command(Cmd.VEL, mm_s)


def rvel_cmd(deg_s: int) -> bytes:
    """RVEL: rotational velocity [deg/s, CCW positive]."""
    return command(Cmd.RVEL, deg_s)


def head_cmd(deg: int) -> bytes:
    """HEAD: turn to the absolute (odometric) heading ``deg`` [deg]."""
    return command(Cmd.HEAD, deg)


def dhead_cmd(deg: int) -> bytes:
    """DHEAD: turn by ``deg`` [deg, CCW positive] from the current heading."""
    return command(Cmd.DHEAD, deg)


def stop_cmd() -> bytes:
    return command(Cmd.STOP)


def e_stop_cmd() -> bytes:
    return command(Cmd.E_STOP)


def config_cmd() -> bytes:
    """CONFIG: ask for a CONFIG packet (0x20)."""
    return command(Cmd.CONFIG)


def sim_set_pose_cmd(x_mm: int, y_mm: int, theta_deg: int) -> bytes:
    """MobileSim SIM_SET_POSE: the integer-type byte, then x, y [mm] and theta [deg] as int32."""
    return command(
        Cmd.SIM_SET_POSE,
        bytes([ARG_INT]) + struct.pack("<iii", int(x_mm), int(y_mm), int(theta_deg)),
    )


def sim_reset_cmd() -> bytes:
    return command(Cmd.SIM_RESET)


#: SIM_STAT arguments: no argument or 0 stops the packets (MobileSim reads a missing argument
#: as 0 and sends nothing), 1 asks for one, 2 for one before every SIP
SIM_STAT_STOP, SIM_STAT_ONCE, SIM_STAT_EVERY_SIP = 0, 1, 2


def sim_stat_cmd(mode: int = SIM_STAT_ONCE) -> bytes:
    """MobileSim SIM_STAT ``mode``: by default ask for one SIM_STAT packet (0x62) with the
    true pose."""
    return command(Cmd.SIM_STAT, mode)


def parse_command(data: bytes) -> tuple[int, int | bytes | None]:
    """(command number, argument) of a client packet's data: an int for an integer argument,
    the string's bytes for a string argument, the raw rest otherwise (None if nothing)."""
    if not data:
        raise DecodeError("empty command packet")
    number, rest = data[0], bytes(data[1:])
    if not rest:
        return number, None
    if rest[0] in (ARG_INT, ARG_NINT) and len(rest) == 3:
        mag = int.from_bytes(rest[1:3], "little")
        return number, mag if rest[0] == ARG_INT else -mag
    if rest[0] == ARG_STR and len(rest) >= 2 and len(rest) == 2 + rest[1]:
        return number, rest[2:]
    return number, rest


def parse_sim_set_pose(arg: int | bytes | None) -> tuple[int, int, int]:
    """(x [mm], y [mm], theta [deg]) of a SIM_SET_POSE argument."""
    if not isinstance(arg, bytes) or len(arg) != 13 or arg[0] != ARG_INT:
        raise DecodeError(f"SIM_SET_POSE argument is not 0x3B + 3 x int32: {arg!r}")
    return struct.unpack("<iii", arg[1:])


# --------------------------------------------------------------------------- receiving
class Receiver:
    """Streaming de-framer: ``feed(bytes) -> [packet data, ...]``.

    Hunts for ``0xFA 0xFB``, waits for the whole length, verifies the checksum. On a bad
    checksum (or an impossible length) it skips one byte and hunts again, so a valid packet that
    starts inside a corrupted one is still found. Counts what it threw away in ``skipped``
    (bytes) and ``bad`` (failed checksums or lengths).

    Cost: packets arriving whole take a short pure-Python path; after garbage the buffer is
    searched in one vectorised pass (:func:`_hunt`: every header candidate's checksum from
    prefix sums, O(1) each), so resynchronising is linear in the bytes received -- 64 KiB of
    header-like garbage (``fa fb ff`` repeated) takes milliseconds, not seconds.
    """

    def __init__(self) -> None:
        self._buf = bytearray()
        self.skipped = 0
        self.bad = 0

    def feed(self, data: bytes) -> list[bytes]:
        self._buf.extend(data)
        return self._scan(final=False)

    @property
    def pending(self) -> int:
        """Bytes held back: the start of a packet that is not complete yet."""
        return len(self._buf)

    def idle(self) -> list[bytes]:
        """The line went quiet with a packet still incomplete. Packets are sent whole, so its
        length byte was garbage: skip bytes and parse what is buffered; returns the packets
        found (a corrupted length would otherwise hold the next ~250 bytes back)."""
        return self._scan(final=True)

    def _scan(self, final: bool) -> list[bytes]:
        buf = self._buf
        out: list[bytes] = []
        pos = 0
        while len(buf) - pos >= 3 and buf[pos : pos + 2] == HEADER and buf[pos + 2] >= 3:
            end = pos + 3 + buf[pos + 2]  # the common case: whole packets, back to back
            if end > len(buf):
                if final:
                    break
                del buf[:pos]
                return out
            body = bytes(buf[pos + 3 : end - 2])
            if checksum(body) != (buf[end - 2] << 8 | buf[end - 1]):
                break
            out.append(body)
            pos = end
        del buf[:pos]
        if not buf:
            return out
        found, keep, bad = _hunt(bytes(buf), final)
        self.bad += bad
        self.skipped += len(buf) - keep - sum(len(b) + 5 for b in found)
        del buf[: len(buf) - keep]
        return out + found


def _alternate_sums(prefix, start, count):
    """Sum of ``arr[start], arr[start + 2], ...`` (``count`` terms each; arrays of starts and
    counts) given ``prefix`` = (prefix sums of ``arr[0::2]``, of ``arr[1::2]``)."""
    out = np.zeros(len(start), dtype=np.int64)
    k = start >> 1
    for parity, sums in enumerate(prefix):
        sel = (start & 1) == parity
        out[sel] = sums[k[sel] + count[sel]] - sums[k[sel]]
    return out


def _hunt(raw: bytes, final: bool) -> tuple[list[bytes], int, int]:
    """Find the packets in ``raw`` as the byte-by-byte hunt would: (packet data in order,
    bytes to keep at the end -- an incomplete candidate, or a last 0xFA that may start a
    header --, candidates that failed their checksum or length). With ``final`` nothing
    incomplete is kept. Every candidate's checksum is computed at once (prefix sums)."""
    arr = np.frombuffer(raw, dtype=np.uint8)
    n = len(arr)
    cand = np.flatnonzero((arr[:-1] == 0xFA) & (arr[1:] == 0xFB))
    size = np.full(len(cand), -1, dtype=np.int64)  # N, -1 where not received yet
    has_n = cand + 2 < n
    size[has_n] = arr[cand[has_n] + 2]
    whole = has_n & (cand + 3 + size <= n)
    ok = whole & (size >= 3)
    length = size[ok] - 2  # data bytes
    start = cand[ok] + 3
    words = length // 2
    prefix = [np.concatenate(([0], np.cumsum(arr[p::2], dtype=np.int64))) for p in (0, 1)]
    high = _alternate_sums(prefix, start, words)
    low = _alternate_sums(prefix, start + 1, words)
    total = (high * 256 + low) & 0xFFFF
    last = arr[np.minimum(start + length - 1, n - 1)].astype(np.int64)
    total = np.where(length % 2 == 1, total ^ last, total)
    sent = arr[start + length].astype(np.int64) << 8 | arr[start + length + 1]
    valid = np.zeros(len(cand), dtype=bool)
    valid[np.flatnonzero(ok)[total == sent]] = True
    waiting = (~whole & (size >= 3)) | ~has_n  # a packet still arriving
    if final:
        waiting[:] = False
    rejected = np.flatnonzero(~valid & ~waiting)
    found: list[bytes] = []
    bad = 0
    cur = 0
    stop = n
    for i in np.flatnonzero(valid | waiting).tolist():
        at = int(cand[i])
        if at < cur:
            continue  # inside a packet already taken
        bad += int(np.searchsorted(rejected, i) - np.searchsorted(rejected, _first_at(cand, cur)))
        if waiting[i]:
            stop = at
            break
        found.append(raw[at + 3 : at + 1 + int(size[i])])
        cur = at + 3 + int(size[i])
    else:
        bad += int(len(rejected) - np.searchsorted(rejected, _first_at(cand, cur)))
    if stop < n:
        keep = n - stop
    else:
        keep = 1 if not final and raw[-1:] == HEADER[:1] and n - 1 >= cur else 0
    return found, keep, bad


def _first_at(cand, pos: int) -> int:
    """Index of the first candidate at or after byte ``pos``."""
    return int(np.searchsorted(cand, pos))


# --------------------------------------------------------------------------- robot -> client
def _cstrings(raw: bytes, count: int) -> tuple[list[str], bytes]:
    """Up to ``count`` NUL-terminated strings from the start of ``raw``, and the rest."""
    out = []
    rest = raw
    for _ in range(count):
        j = rest.find(b"\0")
        if j < 0:
            if rest:
                out.append(rest.decode("latin-1"))
                rest = b""
            break
        out.append(rest[:j].decode("latin-1"))
        rest = rest[j + 1 :]
    return out, rest


@dataclass(frozen=True, slots=True)
class SyncReply:
    """The answer to SYNC0 / SYNC1 / SYNC2; SYNC2's names the robot (name, class, subclass)."""

    number: int
    name: str | None = None
    robot_class: str | None = None
    subclass: str | None = None


def encode_sync_reply(reply: SyncReply) -> bytes:
    body = bytes([reply.number])
    if reply.number == 2:
        for s in (reply.name, reply.robot_class, reply.subclass):
            body += (s or "").encode("latin-1") + b"\0"
    return encode_packet(body)


def decode_sync_reply(data: bytes) -> SyncReply:
    if not data or data[0] not in (0, 1, 2):
        raise DecodeError("not a SYNC reply")
    if data[0] != 2:
        return SyncReply(data[0])
    names, _ = _cstrings(bytes(data[1:]), 3)
    names += [None] * (3 - len(names))
    return SyncReply(2, *names)


_SIP_HEAD = struct.Struct("<HHhhhBHhHBB")  # XPOS .. SONAR COUNT, after the type byte


@dataclass(frozen=True, slots=True)
class Sip:
    """A server information packet (types 0x32 / 0x33), in protocol units (SPEC §9).

    Fields: ``xpos, ypos`` [counts, 15 bits; x DistConvFactor -> mm], ``thpos`` [counts;
    x 2 pi / 4096 -> rad], ``l_vel, r_vel`` [mm/s], ``battery`` [0.1 V], ``stall_bumpers``
    (bit 0 left stall, 1-7 rear bumpers, 8 right stall, 9-15 front bumpers), ``control`` (the
    heading servo's setpoint), ``flags`` (bit 0 motors on, bits 1-4 sonar arrays),
    ``compass``, ``sonars`` ((number, range [mm]), ...) for the sonars fired since the last
    SIP, and ``extra``: the optional trailing fields, kept raw (their layout is not in SPEC §9).
    """

    xpos: int
    ypos: int
    thpos: int
    l_vel: int = 0
    r_vel: int = 0
    battery: int = 0
    stall_bumpers: int = 0
    control: int = 0
    flags: int = 0
    compass: int = 0
    sonars: tuple[tuple[int, int], ...] = ()
    extra: bytes = b""
    type: int = 0x32

    @property
    def battery_v(self) -> float:
        return self.battery / 10.0

    @property
    def motors_on(self) -> bool:
        return bool(self.flags & MOTORS_ON)

    @property
    def sonar_on(self) -> bool:
        return bool(self.flags & SONAR_ARRAYS)

    @property
    def stalled(self) -> bool:
        return bool(self.stall_bumpers & (LEFT_STALL | RIGHT_STALL))

    @property
    def bumped(self) -> bool:
        return bool(self.stall_bumpers & (REAR_BUMPERS | FRONT_BUMPERS))


def encode_sip(sip: Sip) -> bytes:
    """The packet of ``sip`` (used by the emulator and the tests)."""
    if sip.type not in SIP_TYPES:
        raise ValueError(f"SIP type must be 0x32 or 0x33, got {sip.type:#x}")
    head = _SIP_HEAD.pack(
        sip.xpos & 0xFFFF,
        sip.ypos & 0xFFFF,
        sip.thpos,
        sip.l_vel,
        sip.r_vel,
        sip.battery,
        sip.stall_bumpers,
        sip.control,
        sip.flags,
        sip.compass,
        len(sip.sonars),
    )
    sonars = b"".join(struct.pack("<BH", n, r) for n, r in sip.sonars)
    return encode_packet(bytes([sip.type]) + head + sonars + sip.extra)


def decode_sip(data: bytes) -> Sip:
    """A :class:`Sip` from a packet's data (type byte first); DecodeError if it is too short."""
    if not data or data[0] not in SIP_TYPES:
        raise DecodeError("not a SIP")
    need = 1 + _SIP_HEAD.size
    if len(data) < need:
        raise DecodeError(f"SIP of {len(data)} bytes is shorter than its {need} fixed bytes")
    fields = _SIP_HEAD.unpack_from(data, 1)
    count = fields[-1]
    end = need + 3 * count
    if len(data) < end:
        raise DecodeError(
            f"SIP announces {count} sonar readings but holds {(len(data) - need) // 3}"
        )
    sonars = tuple(struct.unpack_from("<BH", data, need + 3 * k) for k in range(count))
    xpos, ypos, thpos, lv, rv, bat, stall, control, flags, compass, _ = fields
    return Sip(
        xpos=xpos & XY_MASK,
        ypos=ypos & XY_MASK,
        thpos=thpos,
        l_vel=lv,
        r_vel=rv,
        battery=bat,
        stall_bumpers=stall,
        control=control,
        flags=flags,
        compass=compass,
        sonars=sonars,
        extra=bytes(data[end:]),
        type=data[0],
    )


@dataclass(frozen=True, slots=True)
class RobotMotion:
    """The motion limits a CONFIG packet reports (the layout ARIA's config reader reads): the
    absolute tops the firmware allows and the current values (FLASH defaults, or what SETV,
    SETRV, SETA, SETRA set). Units: [mm/s], [deg/s], [mm/s^2], [deg/s^2]."""

    trans_vel_top: int
    rot_vel_top: int
    trans_acc_top: int
    rot_acc_top: int
    trans_vel_max: int
    rot_vel_max: int
    trans_acc: int
    trans_decel: int
    rot_acc: int
    rot_decel: int


#: CONFIG after its three strings: the tops (after a byte for four-motor ATs) and PWMMAX, ...
_CONFIG_TOPS = struct.Struct("<BHHHHH")  # ..., ROTVELTOP, TRANSVELTOP, ROTACCTOP, TRANSACCTOP, PWM
#: ... the robot's name (a string), then SIPCYCLE .. TRANSKI (AROS / ARCOS order)
_CONFIG_SETTINGS = struct.Struct("<BBBHHBHHHBHHHHHHHHHHHHHHHH")
_SETTING_NAMES = (
    "sip_cycle", "host_baud", "aux_baud", "gripper", "front_sonar", "rear_sonar",
    "low_battery", "rev_count", "watchdog", "p2mpacs", "stall_val", "stall_count", "joy_vel",
    "joy_rvel", "rot_vel_max", "trans_vel_max", "rot_acc", "rot_decel", "rot_kp", "rot_kv",
    "rot_ki", "trans_acc", "trans_decel", "trans_kp", "trans_kv", "trans_ki",
)  # fmt: skip


@dataclass(frozen=True, slots=True)
class ConfigPacket:
    """A CONFIG packet (0x20): three NUL-terminated strings (robot type, subtype, serial
    number), then ``raw``, the rest as sent. :attr:`motion` reads the motion limits from it
    (None if the packet is too short to hold them)."""

    robot_type: str | None
    subtype: str | None
    serial: str | None
    raw: bytes = b""

    @property
    def motion(self) -> RobotMotion | None:
        raw = self.raw
        if len(raw) < _CONFIG_TOPS.size:
            return None
        _, rv_top, v_top, ra_top, a_top, _ = _CONFIG_TOPS.unpack_from(raw)
        names, rest = _cstrings(raw[_CONFIG_TOPS.size :], 1)
        if not names or len(rest) < _CONFIG_SETTINGS.size:
            return None
        s = dict(zip(_SETTING_NAMES, _CONFIG_SETTINGS.unpack_from(rest), strict=True))
        return RobotMotion(
            trans_vel_top=v_top, rot_vel_top=rv_top, trans_acc_top=a_top, rot_acc_top=ra_top,
            trans_vel_max=s["trans_vel_max"], rot_vel_max=s["rot_vel_max"],
            trans_acc=s["trans_acc"], trans_decel=s["trans_decel"],
            rot_acc=s["rot_acc"], rot_decel=s["rot_decel"],
        )  # fmt: skip


def config_raw(motion: RobotMotion, name: str = "", sip_cycle_ms: int = 100,
               watchdog_ms: int = 2000, rest: bytes = b"") -> bytes:
    """What follows the three strings of a CONFIG packet reporting ``motion`` (the robot
    ``name``, its SIP cycle and watchdog [ms]; every other setting 0), then ``rest``."""
    values = dict.fromkeys(_SETTING_NAMES, 0)
    values.update(
        sip_cycle=sip_cycle_ms, watchdog=watchdog_ms, front_sonar=1, rear_sonar=1,
        rot_vel_max=motion.rot_vel_max, trans_vel_max=motion.trans_vel_max,
        rot_acc=motion.rot_acc, rot_decel=motion.rot_decel, trans_acc=motion.trans_acc,
        trans_decel=motion.trans_decel,
    )  # fmt: skip
    tops = _CONFIG_TOPS.pack(0, motion.rot_vel_top, motion.trans_vel_top, motion.rot_acc_top,
                             motion.trans_acc_top, 400)  # fmt: skip
    settings = _CONFIG_SETTINGS.pack(*(values[k] for k in _SETTING_NAMES))
    return tops + name.encode("latin-1") + b"\0" + settings + rest


def encode_config(cfg: ConfigPacket) -> bytes:
    body = bytes([CONFIG_TYPE])
    for s in (cfg.robot_type, cfg.subtype, cfg.serial):
        body += (s or "").encode("latin-1") + b"\0"
    return encode_packet(body + cfg.raw)


def decode_config(data: bytes) -> ConfigPacket:
    if not data or data[0] != CONFIG_TYPE:
        raise DecodeError("not a CONFIG packet")
    names, rest = _cstrings(bytes(data[1:]), 3)
    names += [None] * (3 - len(names))
    return ConfigPacket(*names, raw=rest)


_SIM_STAT = struct.Struct("<2xIHHHiiii")


@dataclass(frozen=True, slots=True)
class SimStat:
    """MobileSim's SIM_STAT packet (0x62) with the true pose.

    SPEC §9 names the packet but not its layout; cnnav uses MobileSim's documented one
    **[choice]**: after the type byte, 2 unused bytes, ``flags`` u32, ``sim_interval_ms``,
    ``real_interval_ms``, ``last_interval_ms`` u16, then the true ``x_mm``, ``y_mm``, ``z_mm``
    [mm] and ``theta_deg`` [deg] as int32; anything after is kept in ``extra``.
    """

    x_mm: int
    y_mm: int
    theta_deg: int
    z_mm: int = 0
    flags: int = 0
    sim_interval_ms: int = 100
    real_interval_ms: int = 100
    last_interval_ms: int = 100
    extra: bytes = b""


def encode_sim_stat(s: SimStat) -> bytes:
    body = _SIM_STAT.pack(
        s.flags,
        s.sim_interval_ms,
        s.real_interval_ms,
        s.last_interval_ms,
        s.x_mm,
        s.y_mm,
        s.z_mm,
        s.theta_deg,
    )
    return encode_packet(bytes([SIM_STAT_TYPE]) + body + s.extra)


def decode_sim_stat(data: bytes) -> SimStat:
    if not data or data[0] != SIM_STAT_TYPE:
        raise DecodeError("not a SIM_STAT packet")
    if len(data) < 1 + _SIM_STAT.size:
        raise DecodeError(f"SIM_STAT of {len(data)} bytes is too short")
    flags, simint, realint, lastint, x, y, z, th = _SIM_STAT.unpack_from(data, 1)
    return SimStat(
        x_mm=x,
        y_mm=y,
        theta_deg=th,
        z_mm=z,
        flags=flags,
        sim_interval_ms=simint,
        real_interval_ms=realint,
        last_interval_ms=lastint,
        extra=bytes(data[1 + _SIM_STAT.size :]),
    )


@dataclass(frozen=True, slots=True)
class Unknown:
    """A packet of a type cnnav does not decode."""

    type: int
    data: bytes


Packet = SyncReply | Sip | ConfigPacket | SimStat | Unknown


def decode(data: bytes) -> Packet:
    """Decode one packet's data (as returned by :class:`Receiver`); DecodeError if malformed."""
    if not data:
        raise DecodeError("empty packet")
    t = data[0]
    if t in SIP_TYPES:
        return decode_sip(data)
    if t in (0, 1, 2):
        return decode_sync_reply(data)
    if t == CONFIG_TYPE:
        return decode_config(data)
    if t == SIM_STAT_TYPE:
        return decode_sim_stat(data)
    return Unknown(t, bytes(data))


# --------------------------------------------------------------------------- odometry
def dist_conv_factor(subclass: str) -> float:
    """DistConvFactor [mm / count] of a P3-AT subclass; KeyError if unknown."""
    return DIST_CONV[subclass.strip().lower()]


def rot_vel_deg_s(sip: Sip, diff_conv: float) -> float:
    """The rotational velocity [deg/s, CCW] of the SIP's wheel speeds: (R - L) / 2 x
    DiffConvFactor [rad/s per mm/s]."""
    return math.degrees((sip.r_vel - sip.l_vel) / 2.0 * diff_conv)


def wrapped_delta(new: int, old: int) -> int:
    """``new - old`` of a 15-bit counter: a jump of more than 0x1000 means it wrapped."""
    d = (new & XY_MASK) - (old & XY_MASK)
    if d > WRAP_JUMP:
        d -= XY_MASK + 1
    elif d < -WRAP_JUMP:
        d += XY_MASK + 1
    return d


def thpos_rad(thpos: int) -> float:
    """THPOS counts -> heading [rad]."""
    return thpos * ANGLE_CONV


@dataclass(frozen=True, slots=True)
class Odometry:
    """Odometry integrated from SIPs, in the controller's frame.

    ``x_mm, y_mm`` [mm]: displacement since the first SIP; ``theta_rad`` [rad]: the heading
    (THPOS of the first SIP, then unwrapped); ``raw``: the last (XPOS, YPOS, THPOS).
    """

    x_mm: float
    y_mm: float
    theta_rad: float
    raw: tuple[int, int, int] = field(default=(0, 0, 0))

    @property
    def theta_deg(self) -> float:
        return math.degrees(self.theta_rad)


def odometry_step(prev: Odometry | None, sip: Sip, dist_conv: float) -> Odometry:
    """Odometry after ``sip``: the first SIP starts at (0, 0, THPOS); later ones add the
    wrapped XPOS / YPOS deltas x ``dist_conv`` [mm / count] and the wrapped THPOS delta."""
    raw = (sip.xpos & XY_MASK, sip.ypos & XY_MASK, sip.thpos)
    if prev is None:
        return Odometry(0.0, 0.0, thpos_rad(sip.thpos), raw)
    px, py, pth = prev.raw
    dth = thpos_rad(sip.thpos) - thpos_rad(pth)
    dth = (dth + math.pi) % (2 * math.pi) - math.pi
    return Odometry(
        prev.x_mm + wrapped_delta(raw[0], px) * dist_conv,
        prev.y_mm + wrapped_delta(raw[1], py) * dist_conv,
        prev.theta_rad + dth,
        raw,
    )
