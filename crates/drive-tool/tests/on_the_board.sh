#!/usr/bin/env bash
# docs/commissioning.md's "On the board", through erl-drive alone, against
# the virtual board serving shipped commission scenarios as they ship: the
# nameplate from the scenario, commission and save, recall, a speed step on
# the designed drive. The identified set must agree with `host-sim
# commission` on the same scenario within 1 %. Run from the repository root
# after `cargo build --release -p host-sim -p drive-tool`.
set -euo pipefail
bin=target/release
work=$(mktemp -d)
board=""
trap '[ -n "$board" ] && kill "$board" 2>/dev/null; rm -rf "$work"' EXIT

for motor in "$@"; do
    scenario="crates/host-sim/scenarios/commission/$motor.toml"
    port=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
    "$bin/host-sim" board "$scenario" --listen "127.0.0.1:$port" --speed-up 100 &
    board=$!
    drive() { "$bin/erl-drive" --port "tcp:127.0.0.1:$port" --timeout 10 "$@"; }
    up=""
    for _ in $(seq 100); do
        if drive info >/dev/null 2>&1; then up=1; break; fi
        sleep 0.1
    done
    test -n "$up" || { echo "the virtual board did not answer" >&2; exit 1; }

    drive commission --from "$scenario" --save --json "$work/$motor-board.json"
    drive recall
    # Half the rated speed (the nameplate's rpm, read back from the board).
    rpm=$(drive get nameplate.speed)
    rated=$(python3 -c "print(f'{$rpm * 3.14159265 / 60 / 2:.2f}')")
    drive ref "$rated"
    drive start speed --detach
    drive record --seconds 3 --out "$work/$motor-run.csv"
    drive stop
    kill "$board"
    wait "$board" 2>/dev/null || true
    board=""

    "$bin/host-sim" commission "$scenario" --out "$work/$motor-host" >/dev/null
    python3 - "$work/$motor-board.json" "$work/$motor-host/commission.json" "$work/$motor-run.csv" "$rated" <<'EOF'
import csv, json, sys
board, host = (json.load(open(p)) for p in sys.argv[1:3])
value = lambda r, n: next(p["identified"] for p in r["parameters"] if p["name"] == n)
worst = 0.0
for name in ["r_s", "l_sigma", "r_R", "l_M", "j"]:
    b, h = value(board, name), value(host, name)
    e = b / h - 1.0
    worst = max(worst, abs(e))
    print(f"  {name:8} board {b:.6g}  host-sim {h:.6g}  {100 * e:+.3f} %")
assert worst < 0.01, f"the board's identification is {100 * worst:.2f} % from host-sim's"
rows = list(csv.DictReader(open(sys.argv[3])))
speed, asked = float(rows[-1]["speed"]), float(sys.argv[4])
print(f"  speed step: {speed:.2f} rad/s at the end of the recording, {asked} asked")
assert abs(speed - asked) < 0.01 * asked, "the designed drive did not hold the step"
EOF
done
echo "on the board: $* commissioned, saved, recalled and run through erl-drive"
