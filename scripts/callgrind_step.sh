#!/usr/bin/env bash
# Instructions per rig step, and where they go: runs examples/step_profile.rs under callgrind
# with 0 and N steps after settling (bare Rapier step, or the full rig step) and prints the
# difference per step by function. Counts instructions, not time: repeatable whatever else the
# machine is doing. Usage: scripts/callgrind_step.sh [bare|full] [N] [impulse|multibody] [ITERS]
set -euo pipefail
cd "$(dirname "$0")/.."
mode=${1:-bare}; n=${2:-5000}; joints=${3:-impulse}; iters=${4:-}
command -v valgrind >/dev/null || { echo "needs valgrind (Debian: apt-get install valgrind)"; exit 1; }
cargo build --release --example step_profile >/dev/null
out=$(mktemp -d)
for k in 0 "$n"; do
  valgrind --tool=callgrind --callgrind-out-file="$out/cg_$k.out" \
    target/release/examples/step_profile "$mode" "$k" "$joints" $iters >/dev/null 2>&1
done
python3 - "$out/cg_0.out" "$out/cg_$n.out" "$n" <<'PY'
import re, subprocess, sys
def funcs(path):
    text = subprocess.run(["callgrind_annotate", "--threshold=100", path],
                          capture_output=True, text=True).stdout
    d, total = {}, 0
    for line in text.splitlines():
        m = re.match(r"\s*([\d,]+)\s+\([^)]*\)\s+(.*)", line)
        if not m:
            continue
        v = int(m.group(1).replace(",", ""))
        if "PROGRAM TOTALS" in line:
            total = v
        else:
            d[m.group(2)] = d.get(m.group(2), 0) + v
    return d, total
(a, ta), (b, tb) = funcs(sys.argv[1]), funcs(sys.argv[2])
n = int(sys.argv[3])
per = (tb - ta) / n
print(f"{per:.0f} instructions per step")
diff = {k: (b.get(k, 0) - a.get(k, 0)) / n for k in b}
for k, v in sorted(diff.items(), key=lambda x: -x[1])[:int(__import__("os").environ.get("TOP","20"))]:
    name = re.sub(r"<[^<>]*>", "", k).split(" [")[0][-90:]
    print(f"{v:9.0f} {100 * v / per:5.1f}%  {name}")
PY
rm -rf "$out"
