"""The robust codec: round trips of every message type, error kinds, resynchronisation."""

from __future__ import annotations

import pytest

from hardware_io import codec as C
from vineplan import port as P
from vineplan.errors import InvalidInputError, ProtocolError

IMU = P.ImuSample((0.70711, 0.0, 0.0, -0.70711), (0.0125, -1.5, 3.0),
                  (0.01, -9.81, 0.5), (2.5e-05, -4.012e-05, 1e-07), (3, 2, 1, 0))
MOTORS = (P.MotorState(True, 0.5), P.MotorState(False, 0.0, True, 0.125),
          P.MotorState(True, -1.0, False, None))

BODIES = [
    P.MotorPWM(0, 0.5, 0.25), P.MotorPWM(2, -1.0, 0.5), P.MotorPWM(1, 0.0001, 0.001),
    P.StopMotors(), P.EStop(), P.Rearm(), P.Heartbeat(), P.SetPressure(5500.0),
    P.SetPressure(0.0), P.Feed(0.02), P.Feed(-0.01234), P.Brace(True), P.Brace(False),
    C.Hello(1, "vineplan"),
    C.Caps(7, 1, "esp32-base", P.Capabilities("virtual-esp32", max_pwm_duration_s=0.5,
                                              heartbeat_period_s=0.1)),
    C.Caps(8, 1, "b", P.Capabilities("x", spool_encoders=True, motor_current=True,
                                     brace_sensing=True, base_encoder=False, imu=False,
                                     environment=False, pressure_sensor=False)),
    C.Ack(65535), C.Nak(3, "RANGE", "pressure over 20000 Pa"), C.Nak(4, "LATCHED", ""),
    C.DeviceHeartbeat(123456, "ok"), C.DeviceHeartbeat(0, "hb_lost"),
    C.ImuReport(10, IMU), C.EnvReport(20, P.Environment(17.2, 0.394)),
    C.LinkReport(30, 0.87),
    C.StateReport(40), C.StateReport(2**32 - 1, -5, 0.1234, 5500.5, P.BraceState.EXTENDING,
                                     True, MOTORS, frozenset(P.Fault)),
    C.StateReport(41, brace_grip=False, faults=frozenset({P.Fault.ESTOP})),
]


@pytest.mark.parametrize("body", BODIES, ids=lambda b: type(b).__name__)
def test_every_message_type_round_trips(body):
    frame = C.Frame(42, body)
    line = C.encode(frame)
    assert line.startswith(b"$42,") and line.endswith(b"\n") and len(line) <= C.MAX_LINE
    assert C.decode_line(line) == frame
    assert C.Decoder().feed(line) == [frame]


def test_every_port_command_has_a_wire_type():
    kinds = {C.encode(C.Frame(0, b)).split(b",")[1].split(b"*")[0]
             for b in BODIES if isinstance(b, P.COMMAND_TYPES)}
    assert len(kinds) == len(P.COMMAND_TYPES)


def test_crc_is_ccitt_false():
    assert C.crc16(b"123456789") == 0x29B1
    assert C.crc16(b"") == 0xFFFF


@pytest.mark.parametrize("line, kind", [
    (b"hello world", "noise"),
    (b"$1,HB", "syntax"),
    (b"$1,HB*12", "syntax"),
    (b"$1,HB*zzzz", "syntax"),
    (b"$1,HB*0000", "crc"),
    (C.encode(C.Frame(1, P.Heartbeat())).replace(b"HB", b"HC"), "crc"),
])
def test_malformed_lines_name_their_kind(line, kind):
    with pytest.raises(ProtocolError) as info:
        C.decode_line(line)
    assert C.error_kind(info.value) == kind


def _signed(payload: str) -> bytes:
    return b"$" + payload.encode() + b"*%04X\n" % C.crc16(payload.encode())


@pytest.mark.parametrize("payload, kind", [
    ("1,WARP,9", "type"),
    ("1,MOT,3,0.5,0.5", "range"),          # motor 3 does not exist
    ("1,MOT,0,1.5,0.5", "range"),          # duty beyond full
    ("1,MOT,0,0.5,0", "range"),            # zero duration
    ("1,MOT,0,0.5,nan", "field"),
    ("1,MOT,0,0.5,1e3", "field"),          # plain decimals only
    ("1,MOT,0,0.5", "field"),
    ("1,PRES,-3", "range"),
    ("1,BRACE,2", "field"),
    ("70000,HB", "range"),
    ("x,HB", "field"),
    ("1,STA,0,0,0,0,open,-,0:0:0:-,0:0:0:-,0:0:0:-,-", "field"),
    ("1,STA,0,0,0,0,retracted,-,0:0:0:-,0:0:0:-,0:0:0:-,on_fire", "field"),
    ("1,IMU,0,2,0,0,0,0,0,0,0,0,0,0,0,0,3333", "range"),
    ("1,ENV,0,20,1.5", "range"),
    ("1,NAK,1,WHY,x", "field"),
])
def test_wrong_values_are_refused(payload, kind):
    with pytest.raises(ProtocolError) as info:
        C.decode_line(_signed(payload))
    assert C.error_kind(info.value) == kind


def test_decoder_counts_and_resynchronises_on_the_next_line():
    good = C.encode(C.Frame(5, P.StopMotors()))
    stream = (b"boot: ets Jun  8 2016\n" + good[:10] + b"\n" + b"$" + b"9" * 400 + b"\n"
              + _signed("1,WARP") + b"\xff\xfe\n" + good)
    dec = C.Decoder()
    frames = []
    for i in range(0, len(stream), 7):                 # arbitrary chunking
        frames += dec.feed(stream[i:i + 7])
    assert frames == [C.Frame(5, P.StopMotors())]
    assert dec.errors == {"noise": 2, "syntax": 1, "oversized": 1, "type": 1}
    assert dec.buffered == 0


def test_encode_refuses_what_it_cannot_write():
    with pytest.raises(InvalidInputError, match="field"):
        C.encode(C.Frame(1, C.Hello(1, "a,b")))
    with pytest.raises(InvalidInputError, match="body"):
        C.encode(C.Frame(1, "HB"))
    with pytest.raises(InvalidInputError, match="seq"):
        C.encode(C.Frame(70000, P.Heartbeat()))
