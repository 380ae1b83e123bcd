#!/usr/bin/env python3
"""Checks a run's report.html as a reader's browser sees it.

    check_html.py REPORT.html SCREENSHOT.png [--figures N] [--current PNG]

Static: the page loads nothing (no src, href or url() that leaves the page),
holds N inline SVG figures, and every SVG file beside it is well-formed XML.
In a real browser (Debian's chromium, headless): the page loads with no
console message at all (it has no script, so any message is an error, e.g. a
blocked load), and its screenshot, written to SCREENSHOT.png, is not blank.
The screenshot carries the page's SHA-256 (a PNG tEXt chunk, `STAMP`), so
`--current PNG` checks that a committed screenshot (the README's
docs/images/report.png) is of this very page; regenerate it with
`check_html.py out/default/report.html docs/images/report.png --figures 5`.
"""

import hashlib

import argparse
import html.parser
import pathlib
import re
import shutil
import struct
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
import zlib

STAMP = b"wirecal-page-sha256"


class Refs(html.parser.HTMLParser):
    """Collects every attribute that could load something, and counts tags."""

    def __init__(self):
        super().__init__()
        self.refs, self.tags = [], {}

    def handle_starttag(self, tag, attrs):
        self.tags[tag] = self.tags.get(tag, 0) + 1
        for name, value in attrs:
            if name in ("src", "href", "xlink:href", "srcset", "poster", "data") and value:
                self.refs.append(f"<{tag} {name}={value!r}>")
            if name == "style" and value and "url(" in value:
                self.refs.append(f"<{tag} style={value!r}>")


def png_distinct_bytes(path):
    """How many distinct byte values the PNG's decompressed image data holds
    (a blank page: a handful; a page with text and figures: most of 256)."""
    data = path.read_bytes()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError(f"{path}: not a PNG file")
    pos, idat = 8, b""
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos:pos + 4])
        kind = data[pos + 4:pos + 8]
        if kind == b"IDAT":
            idat += data[pos + 8:pos + 8 + length]
        pos += 12 + length
    return len(set(zlib.decompress(idat)))


def chunks(data):
    """The PNG's chunks as (kind, body, start, end) after its signature."""
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError("not a PNG file")
    pos = 8
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos:pos + 4])
        yield data[pos + 4:pos + 8], data[pos + 8:pos + 8 + length], pos, pos + 12 + length
        pos += 12 + length


def stamp(path, digest):
    """Writes the page's digest into the PNG as a tEXt chunk before IEND."""
    data = path.read_bytes()
    body = STAMP + b"\0" + digest.encode()
    chunk = struct.pack(">I", len(body)) + b"tEXt" + body + struct.pack(">I", zlib.crc32(b"tEXt" + body))
    end = next(start for kind, _, start, _ in chunks(data) if kind == b"IEND")
    path.write_bytes(data[:end] + chunk + data[end:])


def stamp_of(path):
    for kind, body, _, _ in chunks(path.read_bytes()):
        if kind == b"tEXt" and body.startswith(STAMP + b"\0"):
            return body[len(STAMP) + 1:].decode()
    return None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("page", type=pathlib.Path)
    ap.add_argument("screenshot", type=pathlib.Path)
    ap.add_argument("--figures", type=int, default=1)
    ap.add_argument("--size", default="1100,1500", help="browser window, px")
    ap.add_argument("--current", type=pathlib.Path, help="a committed screenshot that must be of this page")
    a = ap.parse_args()
    text = a.page.read_text(encoding="utf-8")
    digest = hashlib.sha256(a.page.read_bytes()).hexdigest()
    failures = []
    if a.current is not None:
        try:
            have = stamp_of(a.current)
        except (OSError, ValueError) as e:
            have = f"unreadable ({e})"
        if have != digest:
            failures.append(f"{a.current} is not a screenshot of this page (its stamp {have}, the page's "
                            f"{digest}): regenerate it with `python3 tools/check_html.py out/default/report.html "
                            f"{a.current} --figures {a.figures}` after `cargo run -- run`")

    refs = Refs()
    refs.feed(text)
    if refs.refs:
        failures.append("the page refers to something outside it: " + "; ".join(refs.refs[:5]))
    if re.search(r"@import|url\(", text):
        failures.append("the page's style loads something (@import or url())")
    svgs = refs.tags.get("svg", 0)
    if svgs != a.figures:
        failures.append(f"expected {a.figures} inline SVG figures, found {svgs}")
    if refs.tags.get("table", 0) == 0:
        failures.append("the page holds no table")
    for svg in sorted(a.page.parent.glob("*.svg")):
        try:
            ET.parse(svg)
        except ET.ParseError as e:
            failures.append(f"{svg}: not well-formed XML: {e}")

    browser = shutil.which("chromium") or shutil.which("chromium-browser")
    if browser is None:
        failures.append("no chromium on PATH (apt-get install chromium)")
    else:
        a.screenshot.parent.mkdir(parents=True, exist_ok=True)
        a.screenshot.unlink(missing_ok=True)
        with tempfile.TemporaryDirectory() as profile:
            run = subprocess.run(
                [browser, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
                 "--no-first-run", f"--user-data-dir={profile}", "--enable-logging=stderr",
                 "--v=0", f"--window-size={a.size}", f"--screenshot={a.screenshot}",
                 a.page.resolve().as_uri()],
                capture_output=True, text=True, timeout=180)
        console = [l for l in run.stderr.splitlines() if ":CONSOLE" in l]
        if console:
            failures.append("the browser's console is not silent:\n  " + "\n  ".join(console))
        if run.returncode != 0:
            failures.append(f"chromium exited with {run.returncode}:\n{run.stderr[-2000:]}")
        elif not a.screenshot.exists():
            failures.append("chromium wrote no screenshot")
        else:
            distinct = png_distinct_bytes(a.screenshot)
            if distinct < 64:
                failures.append(f"the screenshot looks blank ({distinct} distinct byte values)")
            stamp(a.screenshot, digest)

    if failures:
        for f in failures:
            print(f"check_html: {a.page}: {f}", file=sys.stderr)
        sys.exit(1)
    print(f"check_html: {a.page}: self-contained, {svgs} figures, silent console; "
          f"screenshot {a.screenshot}")


if __name__ == "__main__":
    main()
