"""The packet codec: SPEC §9's worked packets, round trips, odometry, and a receiver that
survives any byte stream."""

from __future__ import annotations

import math
import struct
import time

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cnnav.p3at import codec
from cnnav.p3at.codec import Cmd


# --------------------------------------------------------------------------- encoding
@pytest.mark.parametrize(
    ("packet", "expected"),
    [
        (codec.sync_cmd(0), "FA FB 03 00 00 00"),
        (codec.enable_cmd(True), "FA FB 06 04 3B 01 00 05 3B"),
        (codec.vel_cmd(-200), "FA FB 06 0B 1B C8 00 D3 1B"),
        (codec.dhead_cmd(-45), "FA FB 06 0D 1B 2D 00 3A 1B"),
        (codec.move_cmd(1000), "FA FB 06 08 3B E8 03 F0 3E"),
    ],
)
def test_spec_worked_packets(packet, expected):
    assert packet == bytes.fromhex(expected)


def test_checksum_xors_an_odd_last_byte():
    assert codec.checksum(b"\x01\x02\x03") == 0x0102 ^ 0x03
    assert codec.checksum(b"\xff\xff\x00\x02") == 0x0001  # kept to 16 bits
    assert codec.checksum(b"") == 0


def test_arguments():
    assert codec.int_arg(0) == b"\x3b\x00\x00"
    assert codec.int_arg(-1) == b"\x1b\x01\x00"
    assert codec.int_arg(0x1234) == b"\x3b\x34\x12"
    assert codec.str_arg("ab") == b"\x2b\x02ab"
    with pytest.raises(ValueError, match="16 bits"):
        codec.int_arg(70000)
    with pytest.raises(ValueError):
        codec.encode_packet(b"")


@pytest.mark.parametrize(
    ("packet", "number", "arg"),
    [
        (codec.sync_cmd(1), 1, None),
        (codec.sync_cmd(2), 2, None),
        (codec.open_cmd(), Cmd.OPEN, None),
        (codec.close_cmd(), Cmd.CLOSE, None),
        (codec.pulse_cmd(), Cmd.PULSE, None),
        (codec.enable_cmd(False), Cmd.ENABLE, 0),
        (codec.setv_cmd(400), Cmd.SETV, 400),
        (codec.move_cmd(-250), Cmd.MOVE, -250),
        (codec.setrv_cmd(150), Cmd.SETRV, 150),
        (codec.vel_cmd(300), Cmd.VEL, 300),
        (codec.head_cmd(359), Cmd.HEAD, 359),
        (codec.dhead_cmd(90), Cmd.DHEAD, 90),
        (codec.rvel_cmd(-30), Cmd.RVEL, -30),
        (codec.sonar_cmd(True), Cmd.SONAR, 1),
        (codec.stop_cmd(), Cmd.STOP, None),
        (codec.e_stop_cmd(), Cmd.E_STOP, None),
        (codec.sim_reset_cmd(), Cmd.SIM_RESET, None),
        (codec.sim_stat_cmd(), Cmd.SIM_STAT, 1),  # without 1 MobileSim sends nothing
        (codec.sim_stat_cmd(0), Cmd.SIM_STAT, 0),
        (codec.config_cmd(), Cmd.CONFIG, None),
        (codec.command(99, "hi"), 99, b"hi"),
    ],
)
def test_command_encoders_parse_back(packet, number, arg):
    (data,) = codec.Receiver().feed(packet)
    assert codec.parse_command(data) == (number, arg)


def test_command_numbers_are_the_specs():
    want = {
        "SYNC0": 0, "SYNC1": 1, "SYNC2": 2, "PULSE": 0, "OPEN": 1, "CLOSE": 2, "ENABLE": 4,
        "SETV": 6, "MOVE": 8, "SETRV": 10, "VEL": 11, "HEAD": 12, "DHEAD": 13, "RVEL": 21,
        "SONAR": 28, "STOP": 29, "E_STOP": 55, "SIM_SET_POSE": 224, "SIM_RESET": 225,
        "SIM_STAT": 237,
    }  # fmt: skip
    assert {name: int(Cmd[name]) for name in want} == want


def test_sim_set_pose_is_a_type_byte_and_three_int32():
    pkt = codec.sim_set_pose_cmd(-1500, 2200, 270)
    assert pkt[3] == 224 and pkt[4] == 0x3B
    assert struct.unpack("<iii", pkt[5:17]) == (-1500, 2200, 270)
    (data,) = codec.Receiver().feed(pkt)
    _, arg = codec.parse_command(data)
    assert codec.parse_sim_set_pose(arg) == (-1500, 2200, 270)


# --------------------------------------------------------------------------- decoding
def _one(packet: bytes):
    (data,) = codec.Receiver().feed(packet)
    return codec.decode(data)


def test_sync2_reply_names_the_robot():
    raw = codec.encode_packet(b"\x02MobileSim\0Pioneer\0p3at\0")
    assert _one(raw) == codec.SyncReply(2, "MobileSim", "Pioneer", "p3at")
    assert _one(codec.encode_packet(b"\x00")) == codec.SyncReply(0)
    reply = codec.SyncReply(2, "x", "Pioneer", "p3at-sh")
    assert _one(codec.encode_sync_reply(reply)) == reply


SIP = codec.Sip(
    xpos=12345,
    ypos=32767,
    thpos=-1024,
    l_vel=-120,
    r_vel=250,
    battery=127,
    stall_bumpers=codec.LEFT_STALL | (1 << 12),
    control=90,
    flags=0x03,
    compass=7,
    sonars=((0, 150), (3, 4999), (7, 65535)),
    extra=b"\x01\x02\x03",
    type=0x33,
)


def test_sip_round_trip():
    got = _one(codec.encode_sip(SIP))
    assert got == SIP
    assert got.battery_v == pytest.approx(12.7)
    assert got.motors_on and got.sonar_on and got.stalled and got.bumped
    assert codec.thpos_rad(got.thpos) == pytest.approx(-math.pi / 2)


def test_sip_fixed_layout_byte_for_byte():
    sip = codec.Sip(xpos=1, ypos=2, thpos=-3, l_vel=4, r_vel=-5, battery=6, stall_bumpers=7,
                    control=8, flags=9, compass=10, sonars=((1, 0x0203),))  # fmt: skip
    data = codec.encode_sip(sip)[3:-2]
    assert data == bytes.fromhex("32 0100 0200 fdff 0400 fbff 06 0700 0800 0900 0a 01 01 0302")


@given(
    xpos=st.integers(0, 0x7FFF),
    thpos=st.integers(-2048, 2048),
    vel=st.integers(-2000, 2000),
    stall=st.integers(0, 0xFFFF),
    sonars=st.lists(st.tuples(st.integers(0, 15), st.integers(0, 0xFFFF)), max_size=16),
    extra=st.binary(max_size=40),
)
def test_sip_round_trip_property(xpos, thpos, vel, stall, sonars, extra):
    sip = codec.Sip(xpos=xpos, ypos=0x7FFF - xpos, thpos=thpos, l_vel=vel, r_vel=-vel,
                    stall_bumpers=stall, sonars=tuple(sonars), extra=extra)  # fmt: skip
    assert _one(codec.encode_sip(sip)) == sip


def test_short_sips_are_decode_errors():
    full = codec.encode_sip(SIP)[3:-2]
    with pytest.raises(codec.DecodeError, match="fixed bytes"):
        codec.decode(full[:10])
    cut = full[: 1 + 19 + 3]  # announces 3 sonar readings, holds 1
    with pytest.raises(codec.DecodeError, match="announces 3"):
        codec.decode(cut)


def test_config_packet_keeps_what_it_cannot_decode():
    pkt = codec.encode_packet(b"\x20Pioneer\0p3at\0AT12345\0\x05\x06\x07")
    assert _one(pkt) == codec.ConfigPacket("Pioneer", "p3at", "AT12345", b"\x05\x06\x07")


def test_sim_stat_round_trip():
    stat = codec.SimStat(x_mm=-1234, y_mm=5678, theta_deg=-90, extra=b"\x09" * 12)
    assert _one(codec.encode_sim_stat(stat)) == stat
    data = codec.encode_sim_stat(stat)[3:-2]
    assert struct.unpack_from("<ii", data, 13) == (-1234, 5678)  # after type, 2, 4, 3 x 2 bytes


def test_unknown_types_are_kept():
    assert _one(codec.encode_packet(b"\x90abc")) == codec.Unknown(0x90, b"\x90abc")


# --------------------------------------------------------------------------- odometry
def _sips(xs, ys=None, ths=None):
    n = len(xs)
    ys = ys or [0] * n
    ths = ths or [0] * n
    return [codec.Sip(xpos=x, ypos=y, thpos=t) for x, y, t in zip(xs, ys, ths, strict=True)]


def _integrate(sips, conv):
    odo = None
    for s in sips:
        odo = codec.odometry_step(odo, s, conv)
    return odo


def test_odometry_integrates_deltas_across_the_15_bit_wrap():
    fwd = _integrate(_sips([32700, 32760, 20, 100]), 0.465)
    assert fwd.x_mm == pytest.approx((60 + 28 + 80) * 0.465)
    back = _integrate(_sips([10, 32760, 32000]), 1.0)
    assert back.x_mm == pytest.approx(-18 - 760)
    y = _integrate(_sips([0, 0], ys=[100, 32700]), 1.0)  # -168, not +32600
    assert y.y_mm == pytest.approx(-168)


def test_odometry_heading_unwraps_thpos():
    odo = _integrate(_sips([0, 0, 0], ths=[1024, 2040, -2040]), 1.0)
    assert odo.theta_rad == pytest.approx((2040 + 16) * codec.ANGLE_CONV)
    assert codec.thpos_rad(1024) == pytest.approx(math.pi / 2)
    assert codec.ANGLE_CONV == pytest.approx(0.001534, abs=1e-6)


def test_dist_conv_factor_by_subclass():
    assert codec.dist_conv_factor("p3at") == 0.465
    assert codec.dist_conv_factor("P3AT-SH") == 1.0
    with pytest.raises(KeyError):
        codec.dist_conv_factor("p3dx")


# --------------------------------------------------------------------------- receiver
def test_receiver_skips_garbage_and_reassembles_split_packets():
    packets = [codec.vel_cmd(100), codec.encode_sip(SIP), codec.sync_cmd(0)]
    stream = b"\x00\xfa\x13\xfb" + b"".join(packets)
    rx = codec.Receiver()
    got = []
    for b in stream:
        got += rx.feed(bytes([b]))
    assert got == [p[3:-2] for p in packets]
    assert rx.skipped == 4


def test_receiver_gives_up_a_bogus_length_when_the_line_goes_quiet():
    good = codec.sync_cmd(0)
    rx = codec.Receiver()
    assert rx.feed(b"\xfa\xfb" + good) == []  # "FA FB FA": waits for a 250-byte packet
    assert rx.pending == 8
    assert rx.idle() == [good[3:-2]]
    assert rx.pending == 0


def test_receiver_resyncs_inside_a_corrupted_packet():
    good = codec.move_cmd(1000)
    bad = b"\xfa\xfb\x08\x01\x02" + good  # claims 8 bytes, swallowing the start of `good`
    rx = codec.Receiver()
    assert rx.feed(bad) == [good[3:-2]]
    assert rx.bad >= 1


VALID = st.sampled_from(
    [codec.sync_cmd(0), codec.enable_cmd(True), codec.vel_cmd(-200), codec.encode_sip(SIP),
     codec.encode_sim_stat(codec.SimStat(1, 2, 3)), codec.encode_packet(bytes(range(1, 200)))]
)  # fmt: skip


@settings(max_examples=300, deadline=None)
@given(st.lists(st.binary(max_size=64), max_size=8))
def test_receiver_never_crashes_and_only_emits_real_packets(chunks):
    rx = codec.Receiver()
    stream = b"".join(chunks)
    for chunk in chunks:
        for data in rx.feed(chunk):
            assert codec.encode_packet(data) in stream  # a checksummed packet of the input
            try:
                codec.decode(data)
            except codec.DecodeError:
                pass


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=300), st.lists(VALID, min_size=1, max_size=4), st.integers(1, 7))
def test_valid_packets_after_garbage_are_read(garbage, packets, split):
    rx = codec.Receiver()
    stream = garbage + b"".join(packets)
    got = []
    for i in range(0, len(stream), split):
        got += rx.feed(stream[i : i + split])
    got += rx.idle()  # the line goes quiet
    assert got[len(got) - len(packets) :] == [p[3:-2] for p in packets]
    assert rx.pending == 0


@settings(max_examples=300, deadline=None)
@given(VALID, st.data(), st.lists(VALID, min_size=1, max_size=3))
def test_truncated_or_corrupted_packets_do_not_hide_the_next(packet, data, after):
    how = data.draw(st.sampled_from(["truncate", "flip"]))
    if how == "truncate":
        broken = packet[: data.draw(st.integers(0, len(packet) - 1))]
    else:
        i = data.draw(st.integers(3, len(packet) - 1))  # a data or checksum byte
        broken = packet[:i] + bytes([packet[i] ^ data.draw(st.integers(1, 255))]) + packet[i + 1 :]
    rx = codec.Receiver()
    got = rx.feed(broken + b"".join(after)) + rx.idle()
    assert got[len(got) - len(after) :] == [p[3:-2] for p in after]
    if how == "flip":
        assert packet[3:-2] not in got[: len(got) - len(after)]


class _ByteByByte:
    """The receiver as first written: skip one byte and hunt again after every bad candidate
    (quadratic in the garbage, but obviously right): the reference for :class:`Receiver`."""

    def __init__(self):
        self.buf = bytearray()

    def feed(self, data: bytes) -> list[bytes]:
        buf = self.buf
        buf.extend(data)
        out = []
        while True:
            i = buf.find(codec.HEADER)
            if i < 0:
                del buf[: len(buf) - (1 if buf[-1:] == b"\xfa" else 0)]
                return out
            del buf[:i]
            if len(buf) < 3:
                return out
            n = buf[2]
            if n >= 3 and len(buf) < 3 + n:
                return out
            body = bytes(buf[3 : 1 + n])
            if n < 3 or codec.checksum(body) != (buf[1 + n] << 8 | buf[2 + n]):
                del buf[:1]
                continue
            del buf[: 3 + n]
            out.append(body)

    def idle(self) -> list[bytes]:
        out = []
        while self.buf:
            del self.buf[:1]
            out += self.feed(b"")
        return out


NOISE = st.lists(
    st.one_of(VALID, st.binary(max_size=40), st.sampled_from([b"\xfa", b"\xfb", b"\xfa\xfb"]),
              st.builds(lambda p, k: p[:k], VALID, st.integers(0, 20))),
    max_size=12,
)  # fmt: skip


@settings(max_examples=400, deadline=None)
@given(NOISE, st.integers(1, 300))
def test_receiver_finds_what_the_byte_by_byte_hunt_finds(parts, split):
    stream = b"".join(parts)
    fast, slow = codec.Receiver(), _ByteByByte()
    got, want = [], []
    for i in range(0, len(stream), split):
        got += fast.feed(stream[i : i + split])
        want += slow.feed(stream[i : i + split])
        assert fast.pending == len(slow.buf)
    assert got + fast.idle() == want + slow.idle()


def test_resynchronising_after_64_kib_of_header_like_garbage_is_linear():
    garbage = b"\xfa\xfb\xff" * (65536 // 3)
    good = codec.encode_sip(SIP)
    rx = codec.Receiver()
    rx.feed(b"\xfa\xfb\xff" * 100 + good)  # warm-up (numpy's first calls)
    rx.idle()
    best = float("inf")
    for _ in range(3):
        rx = codec.Receiver()
        t = time.perf_counter()
        got = rx.feed(garbage) + rx.feed(good)
        got += rx.idle()
        best = min(best, time.perf_counter() - t)
        assert got == [good[3:-2]]
    assert best <= 0.2  # the byte-by-byte (quadratic) hunt took 2.8 s; linear: ~0.015 s idle
