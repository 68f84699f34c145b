"""Package discovery (everything else is in pyproject.toml).

Packages are found, not listed, so a new subpackage (``vineplan.network``, ``sims.*``,
``hardware_io.*``) ships without a config change; ``vineplan.schemas`` is a data-only
namespace package. ``models/`` stays at the top of the repository (the user's layout) and
ships inside the wheel as ``vineplan._bundled`` (``package-dir`` in pyproject.toml), which
no discovery can find, hence the three names added here.
"""

from setuptools import find_namespace_packages, setup

FOUND = find_namespace_packages(include=["vineplan", "vineplan.*", "hardware_io", "hardware_io.*",
                                         "sims", "sims.*"],
                                exclude=["*.__pycache__", "*.__pycache__.*"])
BUNDLED = ["vineplan._bundled", "vineplan._bundled.robots", "vineplan._bundled.networks"]

setup(packages=sorted(set(FOUND) | set(BUNDLED)))
