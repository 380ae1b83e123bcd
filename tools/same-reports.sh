#!/usr/bin/env bash
# Whether a change leaves every 6R figure as it was: runs the embedded default
# study (`embedded`: `wirecal run`) and every scenario `--quick` with one
# wirecal binary into a folder, then
# compares two such folders' report.json byte for byte.
#
#   tools/same-reports.sh run BIN DIR [embedded | SCENARIO.toml ...]   # all without
#   tools/same-reports.sh diff DIR_A DIR_B
#
# `diff` exits 0 when every report.json and compare.json in DIR_A is
# identical in DIR_B, 1 when one
# differs (the first lines of its diff printed), 2 when one is missing.
set -u
case ${1:-} in
run)
  bin=$2 dir=$3
  shift 3
  [ $# -eq 0 ] && set -- embedded scenarios/*.toml
  mkdir -p "$dir"
  for s in "$@"; do
    name=$(basename "$s" .toml)
    rm -rf "${dir:?}/$name"
    if [ "$s" = embedded ]; then
      "$bin" run --quick --out "$dir/$name" >"$dir/$name.log" 2>&1
    else
      "$bin" run "$s" --quick --out "$dir/$name" >"$dir/$name.log" 2>&1
    fi
    echo "$name: exit $?"
  done
  ;;
diff)
  a=$2 b=$3 status=0
  # A comparison scenario writes one report per rig below its folder and a compare.json.
  while read -r rel; do
    if [ ! -f "$b/$rel" ]; then
      echo "$rel: missing in $b"
      status=2
    elif cmp -s "$a/$rel" "$b/$rel"; then
      echo "$rel: identical ($(wc -c <"$a/$rel") bytes)"
    else
      echo "$rel: differs"
      diff "$a/$rel" "$b/$rel" | head -20
      [ $status -eq 0 ] && status=1
    fi
  done < <(cd "$a" && find . -name report.json -o -name compare.json | sort)
  exit $status
  ;;
*)
  echo "usage: $0 run BIN DIR [SCENARIO.toml ...] | diff DIR_A DIR_B" >&2
  exit 2
  ;;
esac
