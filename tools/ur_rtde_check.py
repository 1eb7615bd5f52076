#!/usr/bin/env python3
"""Interoperation check: the PyPI package ur-rtde (UR's de-facto client library, C++ with
Python bindings) against the project's simulated UR3 controller (`cargo xtask ur3-sim`).

- ur_rtde's DashboardClient powers the simulated arm on and releases its brakes;
- ur_rtde's RTDEReceiveInterface connects (protocol version 2, its ~60 output fields chosen
  by the controller's version) and reads getTimestamp, getActualQ, getActualTCPPose,
  getActualTCPForce, getRobotMode and getSafetyMode;
- every reading is compared with the state the simulator recorded for the same timestamp
  (`--record`): equal to the last bit, since both sides carry the same doubles;
- the timestamp advances with the wall clock (real time).

Run by tools/ur_rtde_check.sh, which installs ur-rtde into a virtual environment and starts
the simulator. Exit status 0 when every check holds.
"""

import argparse
import json
import sys
import time


def fail(message):
    print(f"ur_rtde check: FAILED: {message}")
    sys.exit(1)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--host", default="127.0.0.1")
    ap.add_argument("--record", required=True, help="the simulator's --record file")
    ap.add_argument("--seconds", type=float, default=1.0)
    args = ap.parse_args()

    import dashboard_client
    import rtde_receive

    dash = dashboard_client.DashboardClient(args.host)
    dash.connect()
    mode = dash.robotmode()
    if "POWER_OFF" not in mode:
        fail(f"the arm should start powered off, the dashboard says {mode!r}")
    dash.powerOn()
    dash.brakeRelease()
    mode = dash.robotmode()
    if "RUNNING" not in mode:
        fail(f"after power on and brake release the dashboard says {mode!r}")
    safety = dash.safetystatus()
    if "NORMAL" not in safety:
        fail(f"safety status {safety!r}")
    dash.disconnect()

    r = rtde_receive.RTDEReceiveInterface(args.host)
    if not r.isConnected():
        fail("RTDEReceiveInterface did not connect")
    samples = []
    wall0 = time.monotonic()
    t0 = r.getTimestamp()
    while time.monotonic() - wall0 < args.seconds:
        before = r.getTimestamp()
        q, pose, force = r.getActualQ(), r.getActualTCPPose(), r.getActualTCPForce()
        robot, safety = r.getRobotMode(), r.getSafetyMode()
        if r.getTimestamp() == before:  # all from one package
            samples.append((before, q, pose, force, robot, safety))
        time.sleep(0.01)
    wall = time.monotonic() - wall0
    t1 = r.getTimestamp()
    r.disconnect()
    if len(samples) < 20:
        fail(f"only {len(samples)} consistent samples in {args.seconds} s")

    rate = (t1 - t0) / wall
    if not 0.8 < rate < 1.2:
        fail(f"the timestamp advanced {t1 - t0:.3f} s in {wall:.3f} s of wall time")

    # The simulator flushes each period's line; give it a moment to write the last ones.
    time.sleep(0.2)
    recorded = {}
    with open(args.record) as f:
        for line in f:
            line = line.strip()
            if line:
                s = json.loads(line)
                recorded[s["timestamp"]] = s
    matched = 0
    for t, q, pose, force, robot, safety in samples:
        s = recorded.get(t)
        if s is None:
            fail(f"timestamp {t!r} read by ur_rtde is not in the simulator's record")
        for name, got in [
            ("actual_q", q),
            ("actual_TCP_pose", pose),
            ("actual_TCP_force", force),
        ]:
            if list(got) != s[name]:
                fail(f"{name} at t = {t}: ur_rtde read {list(got)}, the simulator served {s[name]}")
        if robot != s["robot_mode"] or safety != s["safety_mode"]:
            fail(f"modes at t = {t}: ur_rtde read {robot}/{safety}, served {s['robot_mode']}/{s['safety_mode']}")
        matched += 1
    last = samples[-1]
    if last[4] != 7 or last[5] != 1:
        fail(f"robot mode {last[4]} and safety mode {last[5]}, expected 7 (RUNNING) and 1 (NORMAL)")
    forces = [abs(x) for s in samples for x in s[3][:3]]
    print(
        f"ur_rtde check: ok: {matched} readings equal to the served state "
        f"(t {samples[0][0]:.3f} .. {samples[-1][0]:.3f} s, timestamp rate {rate:.3f} of the wall "
        f"clock), q = {[round(x, 4) for x in last[1]]}, TCP {[round(x, 4) for x in last[2][:3]]} m, "
        f"largest force component {max(forces):.3f} N; dashboard powered on and released the brakes"
    )


if __name__ == "__main__":
    main()
