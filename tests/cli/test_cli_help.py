"""Every sub-command's --help works (argparse formats all its arguments)."""

from __future__ import annotations

import pytest

from vineplan.cli import COMMANDS, main


def test_every_command_is_registered(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    listed = {line.split()[0] for line in capsys.readouterr().out.splitlines()
              if line.startswith("    ") and not line.startswith("     ")}
    assert listed == set(COMMANDS)


@pytest.mark.parametrize("command", [None, *COMMANDS])
def test_help(command, capsys):
    argv = ["--help"] if command is None else [command, "--help"]
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    assert exit_.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: vineplan" + ("" if command is None else f" {command}"))
