"""docs/protocol.md's test vectors, checked: the spec cannot drift from the codec."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from hardware_io import codec as C
from hardware_io import paper as PP
from vineplan import port as P
from vineplan.errors import ProtocolError

DOC = Path(__file__).resolve().parents[2] / "docs" / "protocol.md"
NS = {"C": C, "P": P, "Frame": C.Frame, "PaperCommand": PP.PaperCommand,
      "PaperReport": PP.PaperReport}


def block(tag: str) -> list[tuple[str, str]]:
    m = re.search(rf"```{tag}\n(.*?)```", DOC.read_text(), re.DOTALL)
    assert m, f"no ```{tag} block in {DOC}"
    return [tuple(line.split("  =>  ")) for line in m.group(1).splitlines()]


def test_the_doc_has_vectors_for_every_message_type():
    kinds = {line.split(",")[1].split("*")[0] for line, _ in block("vectors")}
    assert kinds == {"HELLO", "CAPS", "HB", "MOT", "ACK", "NAK", "STOP", "ESTOP", "REARM",
                     "PRES", "FEED", "BRACE", "DHB", "IMU", "ENV", "LNK", "STA"}


@pytest.mark.parametrize("text, crc", block("crc"))
def test_crc_vectors(text, crc):
    assert C.crc16(text.strip().encode()) == int(crc, 16)


@pytest.mark.parametrize("line, expr", block("vectors"))
def test_line_vectors(line, expr):
    frame = eval(expr, NS)
    assert C.decode_line(line.encode()) == frame
    assert C.encode(frame) == line.encode() + b"\n"


@pytest.mark.parametrize("line, kind", block("rejects"))
def test_reject_vectors(line, kind):
    with pytest.raises(ProtocolError) as info:
        C.decode_line(line.encode())
    assert C.error_kind(info.value) == kind


@pytest.mark.parametrize("line, expr", block("paper"))
def test_paper_vectors(line, expr):
    msg = eval(expr, NS)
    if isinstance(msg, PP.PaperCommand):
        assert PP.decode_command_line(line.encode()) == msg
        assert PP.encode_command(msg) == line.encode() + b"\n"
    else:
        assert PP.decode_report_line(line.encode()) == msg
        assert PP.encode_report(msg) == line.encode() + b"\n"


def test_the_session_example_is_made_of_valid_lines():
    lines = re.findall(r"^    (?:host|device) +(\$\S+)$", DOC.read_text(), re.MULTILINE)
    assert len(lines) >= 5
    for line in lines:
        C.decode_line(line.encode())
