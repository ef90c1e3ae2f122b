#!/usr/bin/env bash
# The build loop: seconds of `cargo build --release` after touching one model file, and the
# lines and operation counts of the generated code per function, per model and per r.
# A model edit rebuilds `flexdyn-models` (models/: build.rs + the generated code) and then,
# incrementally, the root package `flexdyn` (app, CLI); `--timings` per unit is printed for
# the first touch (from cargo's report in target/cargo-timings/).
#
# Usage: scripts/build-loop.sh [model file] (default models/compliant_3rpr.lag)
#   RUNS=n   timed rebuilds of each kind (default 3)
#   OPS=0    skip the size table
# The machine is shared: run it twice and keep the lower numbers, and say so.
set -euo pipefail
cd "$(dirname "$0")/.."
model="${1:-models/compliant_3rpr.lag}"
runs="${RUNS:-3}"
[ -f "$model" ] || { echo "error: no model file $model" >&2; exit 2; }

now() { date +%s.%N; }
timed() { # label, then the command
  local label="$1"; shift
  local s e
  s=$(now)
  "$@" >/dev/null 2>&1 || { echo "error: '$*' failed; rerun it to see why" >&2; exit 1; }
  e=$(now)
  printf '| %s | %.2f |\n' "$label" "$(echo "$e - $s" | bc -l)"
}

# Seconds per rebuilt unit (and rustc's frontend/codegen split) from cargo's last timing report.
units_of_last_timings() {
  python3 - <<'PY' || echo "(no timing report)"
import json
s = open("target/cargo-timings/cargo-timing.html").read()
i = s.find("const UNIT_DATA = ")
j = s.find("];", i)
for u in json.loads(s[i + len("const UNIT_DATA = "):j + 1]):
    if u["duration"] > 0.05:
        parts = ", ".join(f"{n} {d['end'] - d['start']:.2f}" for n, d in (u.get("sections") or []))
        print(f"|   unit {u['name']} {u['target'].strip() or 'lib'} | {u['duration']:.2f} {('(' + parts + ')') if parts else ''} |")
PY
}

echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), $(rustc --version)"
echo "load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
echo
echo "warming up (a full release build of the workspace's root package, untimed)…"
cargo build --release >/dev/null 2>&1 || { echo "error: cargo build --release failed" >&2; exit 1; }
echo
echo "| rebuild after … ($model) | seconds |"
echo "| --- | --: |"
timed "nothing changed (no-op)" cargo build --release
for k in $(seq "$runs"); do
  touch "$model"
  if [ "$k" = 1 ]; then
    timed "touch (same bytes), run $k" cargo build --release --timings
    units_of_last_timings
  else
    timed "touch (same bytes), run $k" cargo build --release
  fi
done
# A change of the text that changes no equation: a trailing comment. Restored on exit.
backup="$(mktemp)"
cp -p "$model" "$backup"
trap 'cp -p "$backup" "$model"; rm -f "$backup"' EXIT
for k in $(seq "$runs"); do
  printf '\n// build-loop probe %s\n' "$k" >> "$model"
  timed "comment added, run $k" cargo build --release
done
cp -p "$backup" "$model"
timed "restored" cargo build --release
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"

if [ "${OPS:-1}" != 0 ]; then
  echo
  FLEXDYN_OPS_ONLY=1 cargo bench --bench derivation 2>/dev/null
fi
