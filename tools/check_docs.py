#!/usr/bin/env python3
"""The README's first-hour block against what `wirecal run` printed.

Usage: check_docs.py README.md STDOUT OUT_DIR

STDOUT is the default run's standard output and OUT_DIR the `--out` it was
given; the README shows the same run into `out/default`. Every line must
match, so a figure that drifts fails CI instead of going stale in the docs.
"""
import sys

MARK = "<!-- wirecal run: stdout -->"


def quoted(readme):
    lines = open(readme, encoding="utf-8").read().split("\n")
    start = lines.index(MARK) + 2  # the marker, then the ```text fence
    end = lines.index("```", start)
    return lines[start:end]


def main():
    readme, stdout, out_dir = sys.argv[1:4]
    want = quoted(readme)
    got = open(stdout, encoding="utf-8").read().replace(out_dir, "out/default").rstrip("\n").split("\n")
    for k, (w, g) in enumerate(zip(want, got)):
        if w != g:
            sys.exit(f"check_docs: {readme}: line {k + 1} of the quoted run differs from the run's output:\n  README: {w}\n  run:    {g}")
    if len(want) != len(got):
        sys.exit(f"check_docs: {readme}: the quoted run has {len(want)} lines, the run printed {len(got)}")
    print(f"check_docs: {readme}'s first-hour block equals the default run's output ({len(got)} lines)")


if __name__ == "__main__":
    main()
