"""Serial-link benchmark (issue 12), over the virtual device's pseudo-terminal.

1. Command-to-acknowledgement round trip (SetPressure, the link's ``send``), median and
   p99, against a baseline in the same run: a bare line echoed back through a pty by a
   thread (the transport and the scheduler alone). Target: median <= 5 ms.
2. Telemetry at the real rates (100 Hz reports, IMU in each, DHT22 every 0.5 s) for
   ``TELEMETRY_S`` wall seconds, and at 10x speed: reports the device sent vs received,
   sequence gaps, queue drops. Target: no drops.
3. Decoder throughput, lines/s, against ``binascii.crc_hqx`` over the same lines alone.

    .venv/bin/python benchmarks/bench_link.py

Exit status 1 if a target is missed. Figures are noisy on a loaded machine; the ratios
against the baselines are what compare across machines.
"""

from __future__ import annotations

import binascii
import os
import statistics
import sys
import threading
import time
import tty
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))   # tests.* test doubles

N_RTT = 2000
TELEMETRY_S = 5.0
RTT_TARGET_S = 0.005


def percentile(xs: list[float], q: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(q * len(xs)))]


def pty_echo_baseline(n: int) -> list[float]:
    """A line written to a pty and echoed back by a thread: transport + wake-up only."""
    import serial

    master, slave = os.openpty()
    tty.setraw(slave)
    stop = threading.Event()

    def echo():
        while not stop.is_set():
            data = os.read(master, 4096)
            os.write(master, data)

    threading.Thread(target=echo, daemon=True).start()
    ser = serial.serial_for_url(os.ttyname(slave), baudrate=921600, timeout=1)
    line = b"$8,PRES,5500*0BCF\n"
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        ser.write(line)
        ser.read_until(b"\n")
        times.append(time.perf_counter() - t0)
    stop.set()
    ser.write(b"\n")
    ser.close()
    os.close(slave)
    return times


def main() -> int:
    from hardware_io import codec as C
    from hardware_io.link import SerialLink
    from hardware_io.virtual import VirtualDevice
    from tests.hardware_io.doubles import SensorPort
    from vineplan import port as P
    from vineplan.errors import LinkLostError

    ok = True
    # 1. round trips
    base = pty_echo_baseline(N_RTT)
    with VirtualDevice(SensorPort()) as dev, SerialLink(dev.path) as link:
        link.poll(0.1)
        rtts = []
        for i in range(N_RTT):
            t0 = time.perf_counter()
            link.send(P.SetPressure(1000.0 + i % 100))
            rtts.append(time.perf_counter() - t0)
            if i % 50 == 0:
                while link.poll(0.0) is not None:      # keep the host active, drain
                    pass
        h = link.health()
    med, p99 = statistics.median(rtts), percentile(rtts, 0.99)
    bmed, bp99 = statistics.median(base), percentile(base, 0.99)
    print(f"pty echo baseline      : median {bmed * 1e3:.3f} ms, p99 {bp99 * 1e3:.3f} ms")
    print(f"command -> ack (send)  : median {med * 1e3:.3f} ms, p99 {p99 * 1e3:.3f} ms "
          f"({N_RTT} commands, {h.retries} retries, ratio to baseline {med / bmed:.1f}x)")
    ok &= med <= RTT_TARGET_S

    # 2. telemetry at the real rates, then 10x
    for speed in (1.0, 10.0):
        with VirtualDevice(SensorPort(), speed=speed) as dev, \
                SerialLink(dev.path, speed=speed) as link:
            got, t_end = 0, time.monotonic() + TELEMETRY_S
            link.poll(0.05)
            sent0 = dev.firmware.stats["reports"]
            while time.monotonic() < t_end:
                if link.poll(0.05) is not None:
                    got += 1
            dev.stop()                                  # then count what is in flight
            sent = dev.firmware.stats["reports"] - sent0
            try:
                while link.poll(0.05 * speed) is not None:
                    got += 1
            except LinkLostError:                       # the stopped device falls silent
                pass
            got += len(link.drain())
            h = link.health()
        rate = sent / TELEMETRY_S
        lost = sent - got
        print(f"telemetry x{speed:<4g}        : {rate:7.0f} reports/s, {sent} sent, {got} "
              f"received, {lost} lost, {h.seq_gaps} seq gaps, {h.telemetry_dropped} dropped, "
              f"{sum(h.rx_errors.values())} bad lines")
        ok &= lost <= 1 and h.seq_gaps == 0 and h.telemetry_dropped == 0

    # 3. decoder throughput
    from tests.hardware_io.test_codec import BODIES
    lines = [C.encode(C.Frame(i % 65536, BODIES[i % len(BODIES)])) for i in range(100_000)]
    blob = b"".join(lines)
    t0 = time.perf_counter()
    n = len(C.Decoder().feed(blob))
    dec_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    for line in lines:
        binascii.crc_hqx(line, 0xFFFF)
    crc_s = time.perf_counter() - t0
    print(f"decoder                : {n / dec_s:,.0f} lines/s ({n} lines; crc_hqx alone "
          f"{len(lines) / crc_s:,.0f} lines/s, ratio {dec_s / crc_s:.1f}x)")
    print(f"rtt_median_ms: {med * 1e3:.3f}")
    print(f"rtt_p99_ms: {p99 * 1e3:.3f}")
    print(f"decoder_lines_per_s: {n / dec_s:.0f}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
