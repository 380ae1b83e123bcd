#!/usr/bin/env bash
# The ROS 2 test bags (tests/it/inputs/ros2/, docs/ros2.md): two bench runs
# (tools/ros2/wires.toml, tracker.toml), their own logs replayed for what an
# import must reproduce, and PyPI's mcap-ros2-support writing the bags from
# the logs' joint angles, readings and points (tools/ros2/bags.py).
#
#   tools/ros2/make-bags.sh tests/it/inputs/ros2   # regenerate the committed bags
#   tools/ros2/make-bags.sh DIR                    # or write them anywhere (.ci/run compares)
#
# WIRECAL_BIN: the folder holding the wirecal binary (default target/debug).
# The pinned writer (tools/ros2/requirements.txt) goes into a venv under
# ~/.cache/wirecal, made once per set of pins.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
out=$(realpath -m "$1")
bin=$(realpath -m "${WIRECAL_BIN:-$here/../../target/debug}")
pins=$(sha256sum "$here/requirements.txt" | cut -c1-12)
venv=$HOME/.cache/wirecal/ros2-venv-$pins
if [[ ! -x $venv/bin/python ]]; then
  python3 -m venv "$venv.tmp"
  "$venv.tmp/bin/pip" install --quiet -r "$here/requirements.txt"
  rm -rf "$venv" && mv "$venv.tmp" "$venv"
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
for run in wires tracker; do
  { "$bin/wirecal" run "$here/$run.toml" --out "$work/$run" &&
    "$bin/wirecal" replay "$work/$run/log.mcap" --out "$work/$run-replay"; } > "$work/$run.log" 2>&1 ||
    { cat "$work/$run.log" >&2; exit 1; }
done
mkdir -p "$out"
rm -f "$out"/*.mcap "$out"/expected.json
"$venv/bin/python" "$here/bags.py" "$work/wires" "$work/wires-replay" "$work/tracker" "$work/tracker-replay" "$out"
