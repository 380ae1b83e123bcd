#!/usr/bin/env bash
# Measures the identifiable-parameter counts behind docs/identifiability.md:
# portal with 1..6 sensors and the isotropic rig, 102 poses, default tolerance.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --quiet --release --bin wirecal
bin=target/release/wirecal
printf '%-10s %7s %10s %6s %10s %10s\n' rig sensors parameters rank O1 condition
row() {
  "$bin" identifiability "$@" --json | python3 -c '
import json, sys
v = json.load(sys.stdin); o = v["observability"]
print(len(v["names"]), v["rank"], "%.3e" % o["o1"], "%.3e" % o["condition"])'
}
for n in 1 2 3 4 5 6; do
  read -r p r o1 c < <(row --rig portal --sensors "$n")
  printf '%-10s %7s %10s %6s %10s %10s\n' portal "$n" "$p" "$r" "$o1" "$c"
done
read -r p r o1 c < <(row --rig isotropic)
printf '%-10s %7s %10s %6s %10s %10s\n' isotropic 6 "$p" "$r" "$o1" "$c"
