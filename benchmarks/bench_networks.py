"""Pipe-network loading benchmark (issue 4).

Prints the load time of EPANET's Net6 (3,892 links, shipped inside the installed wntr
package) and of a generated 100,000-pipe grid saved in the project's own JSON format,
with ratios; the last two lines are ``net6_load_s: N`` and ``grid100k_load_s: N``.
Target: Net6 in <= 2 s on a 2-core machine (exit status 1 if missed).

    .venv/bin/python benchmarks/bench_networks.py
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from pathlib import Path

NET6_TARGET_S = 2.0
REPEAT = 5


def timed(fn, repeat: int = REPEAT) -> tuple[float, float, object]:
    """(first run, median of the rest, result): the first includes imports and caches."""
    times, result = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
    return times[0], statistics.median(times[1:] or times), result


def main() -> int:
    t0 = time.perf_counter()
    import wntr

    from vineplan.network.generators import grid_network_with_pipes
    from vineplan.network.io import load_network, save_network
    import_s = time.perf_counter() - t0

    net6_path = Path(wntr.__file__).parent / "library" / "networks" / "Net6.inp"
    wntr_first, wntr_s, _ = timed(lambda: wntr.network.WaterNetworkModel(str(net6_path)))
    net6_first, net6_s, net6 = timed(lambda: load_network(net6_path))

    t0 = time.perf_counter()
    grid = grid_network_with_pipes(100_000)
    build_s = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        json_path = save_network(grid, Path(tmp) / "grid100k.json")
        save_s = time.perf_counter() - t0
        grid_first, grid_s, loaded = timed(lambda: load_network(json_path), repeat=3)
        assert loaded == grid, "round trip changed the grid"
        small = grid_network_with_pipes(10_000)
        yaml_path = save_network(small, Path(tmp) / "grid10k.yaml")
        _, yaml10k_s, _ = timed(lambda: load_network(yaml_path), repeat=2)

    links = len(net6.pipes)
    pipes = len(grid.pipes)
    print(f"imports (wntr, vineplan)          : {import_s:.3f} s")
    print(f"Net6: {len(net6.nodes)} nodes, {links} links")
    print(f"  wntr alone (first / median)      : {wntr_first:.3f} / {wntr_s:.3f} s")
    print(f"  load_network (first / median)    : {net6_first:.3f} / {net6_s:.3f} s "
          f"({net6_s / wntr_s:.2f} x wntr alone)")
    print(f"  per link                         : {net6_s / links * 1e6:.1f} us")
    print(f"  target <= {NET6_TARGET_S:.1f} s                  : "
          f"{'met' if net6_s <= NET6_TARGET_S else 'MISSED'} ({net6_s / NET6_TARGET_S:.1%} of target)")
    print(f"grid: {len(grid.nodes)} nodes, {pipes} pipes")
    print(f"  generate in memory               : {build_s:.3f} s")
    print(f"  save JSON                        : {save_s:.3f} s")
    print(f"  load JSON (first / median)       : {grid_first:.3f} / {grid_s:.3f} s")
    print(f"  per pipe                         : {grid_s / pipes * 1e6:.1f} us "
          f"({(grid_s / pipes) / (net6_s / links):.2f} x Net6's time per link)")
    print(f"  10,000-pipe grid from YAML       : {yaml10k_s:.3f} s "
          f"({(yaml10k_s / len(small.pipes)) / (grid_s / pipes):.1f} x JSON per pipe; "
          "use JSON for big networks)")
    print(f"net6_load_s: {net6_s:.4f}")
    print(f"grid100k_load_s: {grid_s:.4f}")
    return 0 if net6_s <= NET6_TARGET_S else 1


if __name__ == "__main__":
    sys.exit(main())
