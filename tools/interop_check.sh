#!/usr/bin/env bash
# Third-party clients against `cargo xtask ur3-sim`: ur-rtde (tools/ur_rtde_check.py), once
# as a CB3 (125 Hz) on 127.0.0.2 and once as an e-Series (500 Hz) on 127.0.0.1, and pynetft
# (tools/netft_check.py) against the simulated Net F/T of the second. Installs ur-rtde 1.6.x
# and pynetft 2.x from PyPI into target/interop-venv, a virtual environment of its own.
set -euo pipefail
cd "$(dirname "$0")/.."
venv=target/interop-venv
if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
fi
"$venv/bin/pip" install --quiet --disable-pip-version-check 'ur-rtde>=1.6,<1.7' 'pynetft>=2,<3'
cargo build --quiet -p xtask
pid=
trap '[ -n "$pid" ] && kill "$pid" 2>/dev/null || true' EXIT
for run in "cb3 127.0.0.2" "e-series 127.0.0.1 --netft"; do
    set -- $run
    robot=$1 host=$2 netft=${3:-}
    out=target/ur3-sim-$robot
    rm -f "$out".record.jsonl
    cargo xtask ur3-sim --robot "$robot" --host "$host" $netft --record "$out".record.jsonl \
        > "$out".out 2> "$out".log &
    pid=$!
    for _ in $(seq 1 300); do
        grep -q "listening on $host" "$out".out 2>/dev/null && break
        kill -0 "$pid" 2>/dev/null || { cat "$out".log; exit 1; }
        sleep 0.1
    done
    echo "ur_rtde check: $robot on $host"
    "$venv/bin/python" tools/ur_rtde_check.py --host "$host" --record "$out".record.jsonl
    if [ -n "$netft" ]; then
        echo "pynetft check: the simulated Net F/T on $host"
        "$venv/bin/python" tools/netft_check.py --host "$host" --record "$out".record.jsonl
    fi
    kill -TERM "$pid"
    wait "$pid" || { echo "ur3-sim did not stop cleanly on SIGTERM"; cat "$out".log; exit 1; }
    pid=
    tail -n 2 "$out".log
done
