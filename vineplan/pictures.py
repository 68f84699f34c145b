"""One rule for picture files, used by every plot: the formats and the checks before drawing.

A picture is written as PNG, SVG or PDF (what matplotlib's Agg, SVG and PDF backends
write without extra software), chosen by the file's extension. The path is checked
before any drawing starts, so a typo costs no work and gives one clear error
(:class:`~vineplan.errors.OutputFileError`), never a traceback from deep in matplotlib.

>>> picture_path("route.svg").suffix
'.svg'
>>> picture_path("route.jpg")
Traceback (most recent call last):
...
vineplan.errors.OutputFileError: route.jpg: unsupported picture format '.jpg' (expected a .png, .svg or .pdf file name)
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from vineplan.errors import OutputFileError

#: picture formats every plot writes, by file extension
PICTURE_FORMATS = ("png", "svg", "pdf")


def picture_path(path: str | Path) -> Path:
    """``path`` as a Path, checked: a known picture extension, an existing folder."""
    path = Path(path)
    fmt = path.suffix.lower().lstrip(".")
    if fmt not in PICTURE_FORMATS:
        shown = path.suffix or "(no extension)"
        raise OutputFileError(path, f"unsupported picture format {shown!r} (expected a "
                              f"{', '.join('.' + f for f in PICTURE_FORMATS[:-1])} or "
                              f".{PICTURE_FORMATS[-1]} file name)")
    folder = path.parent
    if not folder.is_dir():
        problem = "is not a folder" if folder.exists() else "does not exist"
        raise OutputFileError(path, f"folder {str(folder)!r} {problem} (expected an existing "
                              "folder for the picture)")
    if path.is_dir():
        raise OutputFileError(path, "is a folder (expected a picture file name)")
    return path


def save_figure(fig: Any, path: str | Path, **options: Any) -> Path:
    """Write a matplotlib Figure to ``path`` (checked by :func:`picture_path`), in the
    format its extension names; an OS error (permissions, full disk) becomes an
    :class:`~vineplan.errors.OutputFileError`. ``options`` go to ``Figure.savefig``."""
    path = picture_path(path)
    try:
        fig.savefig(path, format=path.suffix.lower().lstrip("."), **options)
    except OSError as exc:
        raise OutputFileError(path, f"cannot be written ({exc.strerror or exc})") from None
    return path


__all__ = ["PICTURE_FORMATS", "picture_path", "save_figure"]
