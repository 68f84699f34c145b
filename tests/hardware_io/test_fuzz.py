"""The decoders under 100,000+ generated inputs: nothing escapes but the declared
ProtocolError (and the stream decoders raise nothing at all), nothing hangs, memory stays
bounded, and a single flipped bit never yields a message (CRC-16 catches every one)."""

from __future__ import annotations

import random

from hypothesis import given, settings
from hypothesis import strategies as st

from hardware_io import codec as C
from hardware_io import paper as PP
from tests.hardware_io.test_codec import BODIES
from vineplan import port as P
from vineplan.errors import ProtocolError

CORPUS = [C.encode(C.Frame(i, b)) for i, b in enumerate(BODIES)]


def mutate(rng: random.Random, line: bytes) -> bytes:
    kind = rng.randrange(7)
    b = bytearray(line)
    if kind == 0:                                    # bit flips
        for _ in range(rng.randint(1, 4)):
            i = rng.randrange(len(b))
            b[i] ^= 1 << rng.randrange(8)
    elif kind == 1:                                  # truncation
        b = b[:rng.randrange(len(b))]
    elif kind == 2:                                  # random bytes inserted
        i = rng.randrange(len(b))
        b[i:i] = rng.randbytes(rng.randint(1, 20))
    elif kind == 3:                                  # pure garbage
        b = bytearray(rng.randbytes(rng.randint(0, 300)))
    elif kind == 4:                                  # splice of two lines
        other = rng.choice(CORPUS)
        b = b[:rng.randrange(len(b))] + other[rng.randrange(len(other)):]
    elif kind == 5:                                  # a field replaced
        parts = bytes(b).split(b",")
        parts[rng.randrange(len(parts))] = rng.choice(
            [b"", b"-1", b"99999999999", b"nan", b"1e9", b"\xff", b"-", b"0:0", b"x" * 50])
        b = bytearray(b",".join(parts))
    else:                                            # an oversized line
        b = bytearray(b"$" + rng.randbytes(rng.randint(C.MAX_LINE, 3 * C.MAX_LINE)))
    return bytes(b)


def test_decoder_survives_100k_mutated_inputs():
    rng = random.Random(20261214)
    dec = C.Decoder()
    n_inputs = 0
    for _ in range(100_000):
        data = mutate(rng, rng.choice(CORPUS))
        try:
            C.decode_line(data)
        except ProtocolError:
            pass
        cut = rng.randrange(len(data) + 1)
        for piece in (data[:cut], data[cut:]):
            for frame in dec.feed(piece):
                assert isinstance(frame, C.Frame)
        assert dec.buffered <= C.MAX_LINE
        n_inputs += 1
    assert n_inputs >= 100_000
    assert dec.error_count > 50_000 and len(dec.recent) <= 16
    assert dec.feed(b"\n" + CORPUS[0]) == [C.decode_line(CORPUS[0])]   # still in sync


def test_a_single_bit_flip_never_decodes():
    rng = random.Random(7)
    for _ in range(20_000):
        line = bytearray(rng.choice(CORPUS))
        i = rng.randrange(len(line) - 1)             # not the newline itself
        line[i] ^= 1 << rng.randrange(8)
        frames = C.Decoder().feed(bytes(line) + b"\n")
        assert frames == []


def test_paper_decoders_survive_mutations():
    rng = random.Random(3)
    corpus = [b"1,100,10\n", b"0,-50,0.5\n",
              PP.encode_report(PP.PaperReport(5, BODIES[21].imu, 12))]
    for kind in ("command", "report"):
        dec = PP.PaperDecoder(kind)
        for _ in range(10_000):
            for msg in dec.feed(mutate(rng, rng.choice(corpus))):
                assert isinstance(msg, (PP.PaperCommand, PP.PaperReport))


def test_a_flood_without_newlines_stays_bounded():
    dec = C.Decoder()
    chunk = bytes(range(256)).replace(b"\n", b"") * 16
    for _ in range(2_000):                            # about 8 MB
        assert dec.feed(chunk) == []
        assert dec.buffered <= C.MAX_LINE
    assert dec.errors["oversized"] == 1
    assert dec.feed(b"\n" + CORPUS[3]) == [C.decode_line(CORPUS[3])]


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=400), st.integers(1, 64))
def test_any_bytes_in_any_chunks(data, step):
    dec = C.Decoder()
    for i in range(0, len(data), step):
        dec.feed(data[i:i + step])
    assert dec.buffered <= C.MAX_LINE


@settings(max_examples=300, deadline=None)
@given(st.integers(0, 2), st.integers(-10_000, 10_000), st.integers(1, 500),
       st.integers(0, 65535))
def test_motor_commands_round_trip_at_wire_resolution(motor, duty_e4, dur_ms, seq):
    frame = C.Frame(seq, P.MotorPWM(motor, duty_e4 / 10_000, dur_ms / 1000))
    assert C.decode_line(C.encode(frame)) == frame
