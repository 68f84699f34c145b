"""Network pictures: headless PNGs with routes and markers."""

from __future__ import annotations

import pytest

from vineplan.errors import InvalidInputError, OutputFileError, UnknownIdError
from vineplan.network.plot import MARKER_STYLES, plot_network

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("name", ["lab3d", "maze2d", "antigravity", "burrow"])
def test_plot_writes_a_png(bundled, tmp_path, name):
    path = plot_network(bundled[name], tmp_path / f"{name}.png", show_ids=True)
    data = path.read_bytes()
    assert data.startswith(PNG) and len(data) > 10_000


def test_plot_with_route_and_every_marker_style(bundled, tmp_path):
    markers = [(n, style, style) for n, style in zip(["IN", "J1", "J2", "J3", "GOAL"], MARKER_STYLES)]
    path = plot_network(bundled["maze2d"], tmp_path / "route.png", route_pipes=["M1", "M2", "M3"],
                        markers=markers, title="route")
    plain = plot_network(bundled["maze2d"], tmp_path / "plain.png", title="route")
    assert path.read_bytes().startswith(PNG) and path.read_bytes() != plain.read_bytes()


def test_plot_rejects_unknown_ids_and_styles(bundled, tmp_path):
    net = bundled["maze2d"]
    with pytest.raises(UnknownIdError, match="M1"):
        plot_network(net, tmp_path / "x.png", route_pipes=["M11"])
    with pytest.raises(UnknownIdError, match="unknown node"):
        plot_network(net, tmp_path / "x.png", markers=[("J9", "", "steer")])
    with pytest.raises(InvalidInputError, match="one of: start"):
        plot_network(net, tmp_path / "x.png", markers=[("J1", "", "sparkle")])
    with pytest.raises(InvalidInputError, match="triple"):
        plot_network(net, tmp_path / "x.png", markers=["J1"])
    with pytest.raises(OutputFileError, match="unsupported picture format '.jpg'"):
        plot_network(net, tmp_path / "x.jpg")
    assert not (tmp_path / "x.png").exists()


@pytest.mark.parametrize("suffix, magic", [(".svg", b"<?xml"), (".pdf", b"%PDF"), (".PNG", PNG)])
def test_plot_writes_every_picture_format(bundled, tmp_path, suffix, magic):
    path = plot_network(bundled["lab3d"], tmp_path / f"lab3d{suffix}")
    assert path.read_bytes().startswith(magic)


def test_plot_into_a_missing_folder_is_one_clear_error(bundled, tmp_path):
    with pytest.raises(OutputFileError, match="folder .*nowhere.* does not exist"):
        plot_network(bundled["lab3d"], tmp_path / "nowhere" / "x.png")
