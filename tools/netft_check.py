#!/usr/bin/env python3
"""Interoperation check: the PyPI package pynetft (2.x, a C++ Net F/T client with Python
bindings) against the simulated ATI Net F/T of `cargo xtask ur3-sim --netft`.

- pynetft reads the calibration from the simulated sensor's page (not configured here);
- it streams RDT records; none is lost, duplicated or malformed;
- every sample's wrench equals, within one count, the wrench the simulator recorded for that
  F/T sequence number (`--record`).

Run by tools/interop_check.sh. Exit status 0 when every check holds.
"""

import argparse
import json
import sys
import time


def fail(message):
    print(f"pynetft check: FAILED: {message}")
    sys.exit(1)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--host", default="127.0.0.1")
    ap.add_argument("--rdt-port", type=int, default=49152)
    ap.add_argument("--http-port", type=int, default=8080)
    ap.add_argument("--record", required=True)
    ap.add_argument("--samples", type=int, default=500)
    args = ap.parse_args()

    import pynetft

    cfg = pynetft.Config(sensor_host=args.host, rdt_port=args.rdt_port, http_port=args.http_port)
    samples = []
    with pynetft.Client(cfg, queue_size=4096) as c:
        c.start()
        if not c.wait_for_first_sample(5.0):
            fail("no first sample within 5 s")
        for s in c.samples(timeout=2.0):
            samples.append(s)
            if len(samples) >= args.samples:
                break
        health = c.health()
    if len(samples) < args.samples:
        fail(f"only {len(samples)} samples")
    cal = health.sensor_configuration.calibration
    if health.sensor_configuration.source != pynetft.CalibrationSource.SENSOR:
        fail(f"the calibration did not come from the sensor: {health.sensor_configuration.source}")
    for name in ["lost_count", "duplicate_count", "out_of_order_count", "malformed_count", "device_error_count"]:
        if getattr(health, name) != 0:
            fail(f"{name} = {getattr(health, name)}")

    time.sleep(0.2)
    recorded = {}
    with open(args.record) as f:
        for line in f:
            line = line.strip()
            if line:
                for row in json.loads(line).get("netft", []):
                    recorded[row[0]] = row[1:]
    count = 1.0 / cal.counts_per_force_unit
    worst = 0.0
    for s in samples:
        r = recorded.get(s.ft_sequence)
        if r is None:
            fail(f"F/T sequence {s.ft_sequence} is not in the simulator's record")
        if s.status != 0:
            fail(f"status {s.status:#x} at {s.ft_sequence}")
        for got, want in zip(s.wrench, r):
            worst = max(worst, abs(got - want))
    if worst > 0.51 * count + 1e-12:
        fail(f"a wrench component differs by {worst} from the served one (one count is {count})")
    f = samples[-1].force
    print(
        f"pynetft check: ok: {len(samples)} samples equal to the served wrench within half a count "
        f"(worst {worst:.2e}, a count {count:.0e} N), calibration read from the sensor "
        f"({cal.counts_per_force_unit:.0f} counts/{cal.force_unit.value}, "
        f"{cal.counts_per_torque_unit:.0f} counts/{cal.torque_unit.value}), none lost, "
        f"receive rate {health.receive_rate_hz:.0f} Hz, last force {[round(x, 3) for x in f]} N"
    )


if __name__ == "__main__":
    main()
