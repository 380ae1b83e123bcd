#!/usr/bin/env python3
"""Every quoted figure, table and command in README.md and docs/ is generated or dated.

Usage: check_docs.py [--write] [--run NAME=DIR]... FILE.md...

NAME=DIR is a run CI made (`--out DIR`); its standard output, where quoted,
is DIR.stdout. Markers are HTML comments (invisible once rendered):

  <!-- generated: NAME:FILE -->        before a ``` fence: the fence holds FILE
                                      of run NAME verbatim (FILE `stdout`: the
                                      run's standard output), DIR written as
                                      out/NAME.
  <!-- generated: NAME:FILE table K --> before a markdown table: the table is
                                      the K-th table (from 1) of FILE, a .md.
  VALUE<!-- = NAME:FILE:PATH [FMT] [*SCALE] -->
                                      an inline figure: PATH in the JSON or
                                      TOML FILE (keys and indexes joined by
                                      `.`, `[key=value]` picks a list's item),
                                      times SCALE, formatted by FMT (Python's
                                      format spec), must read VALUE.
  <!-- as of COMMIT: HOW -->          before a table or fence: measured on
                                      COMMIT (an ancestor of HEAD) by HOW;
                                      not re-checked since.
  <!-- example: WHAT -->              before a table or fence: an illustration
                                      (an input's layout), nothing measured.
  <!-- defaults: PATH -->             before a table: the code's defaults,
                                      from PATH (which must exist).

Lint: each table or ```text fence with a decimal figure (outside code spans) is covered by
one of these markers (on the lines just before it, blank lines between), or
by the paragraph just before it naming the commit it was measured on
(`commit abc1234`, an ancestor of HEAD). Every `commit HASH` in the files
must be an ancestor of HEAD.

--write regenerates every generated block and inline figure in place (after
a re-measured run: `check_docs.py --write --run default=out/default …`).
"""
import argparse
import json
import pathlib
import re
import subprocess
import sys
import tomllib

GENERATED = re.compile(r"^<!-- generated: (\w[\w-]*):(\S+?)(?: table (\d+))? -->$")
AS_OF = re.compile(r"^<!-- as of ([0-9a-f]{7,40}): (.+) -->$")
NOT_MEASURED = re.compile(r"^<!-- (example|defaults): (.+) -->$")
INLINE = re.compile(r"([^\s/(),;<>|]+)<!-- = (\w[\w-]*):([^:\s]+):(\S+)((?: [^*\s]\S*)?)((?: \*\S+)?) -->")
COMMIT = re.compile(r"\bcommits? ([0-9a-f]{7,40})\b")
FIGURE = re.compile(r"(?<![\w.])\d+\.\d{2,}(?![\w.])")  # a measured-looking figure


class Docs:
    def __init__(self, runs, write):
        self.runs, self.write = runs, write
        self.failures, self.counts = [], {"blocks": 0, "tables": 0, "figures": 0, "dated": 0}
        self.ancestors = {}

    def fail(self, where, what):
        self.failures.append(f"{where}: {what}")

    def run_dir(self, name, where):
        if name not in self.runs:
            raise LookupError(f"no --run {name}=DIR given")
        return self.runs[name]

    def text_of(self, name, file, where):
        d = self.run_dir(name, where)
        path = pathlib.Path(str(d) + ".stdout") if file == "stdout" else d / file
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as e:
            raise LookupError(f"{path}: {e.strerror}") from None
        return text.replace(str(d), f"out/{name}")

    def value_of(self, name, file, path, where):
        text = self.text_of(name, file, where)
        value = tomllib.loads(text) if file.endswith(".toml") else json.loads(text)
        for step in re.findall(r"\[[^\]]*\]|[^.\[\]]+", path):
            if step.startswith("["):
                key, _, want = step[1:-1].partition("=")
                hits = [v for v in value if str(v.get(key)) == want]
                if len(hits) != 1:
                    raise LookupError(f"{path}: {len(hits)} items with {key}={want}")
                value = hits[0]
            elif isinstance(value, list):
                value = value[int(step)]
            else:
                if step not in value:
                    raise LookupError(f"{path}: no key {step!r} (has {', '.join(map(str, value))})")
                value = value[step]
        return value

    def is_ancestor(self, commit):
        if commit not in self.ancestors:
            r = subprocess.run(["git", "merge-base", "--is-ancestor", commit, "HEAD"], capture_output=True)
            self.ancestors[commit] = r.returncode == 0
        return self.ancestors[commit]

    def check(self, md):
        lines = md.read_text(encoding="utf-8").split("\n")
        out, k = [], 0
        covered = False  # a marker or a dated paragraph stands just before
        paragraph = []
        fence = None
        while k < len(lines):
            line = lines[k]
            where = f"{md}:{k + 1}"
            if fence is None:
                for commit in COMMIT.findall(line):
                    if not self.is_ancestor(commit):
                        self.fail(where, f"commit {commit} is not an ancestor of HEAD")
                line = self.inline(line, where)
            m = GENERATED.match(line) if fence is None else None
            if m:
                out.append(line)
                k += 1
                while k < len(lines) and not lines[k].strip():
                    out.append(lines[k])
                    k += 1
                end = block_end(lines, k)
                try:
                    want = self.generated(m, lines[k:end], where)
                except LookupError as e:
                    self.fail(where, str(e))
                    want = lines[k:end]
                if want != lines[k:end]:
                    if self.write:
                        print(f"check_docs: {where}: regenerated from {m[1]}:{m[2]}")
                    else:
                        self.fail(where, differs(lines[k:end], want, m))
                out.extend(want if self.write else lines[k:end])
                k = end
                covered, paragraph = False, []
                continue
            a = AS_OF.match(line) if fence is None else None
            if a:
                if not self.is_ancestor(a[1]):
                    self.fail(where, f"commit {a[1]} is not an ancestor of HEAD")
                self.counts["dated"] += 1
                covered = True
            elif fence is None and NOT_MEASURED.match(line):
                n = NOT_MEASURED.match(line)
                if n[1] == "defaults" and not pathlib.Path(n[2]).exists():
                    self.fail(where, f"defaults from {n[2]}, which does not exist")
                covered = True
            elif line.startswith("```"):
                if fence is None:
                    fence = k
                    body = lines[k + 1:block_end(lines, k) - 1]
                    if line.strip() == "```text" and any(FIGURE.search(r) for r in body) \
                            and not (covered or dated(paragraph)):
                        self.fail(where, "a quoted output neither generated nor dated "
                                  "(<!-- generated: … --> or <!-- as of COMMIT: how -->)")
                else:
                    fence = None
                    covered, paragraph = False, []
            elif fence is None and line.startswith("|"):
                end = block_end(lines, k)
                if any(FIGURE.search(strip_marked(r)) for r in lines[k:end]) and not (covered or dated(paragraph)):
                    self.fail(where, "a table of figures neither generated nor dated "
                              "(<!-- generated: … --> or <!-- as of COMMIT: how -->)")
                out.extend(self.inline(r, f"{md}:{j + 1}") for j, r in enumerate(lines[k:end], k))
                k = end
                covered, paragraph = False, []
                continue
            elif fence is None and line.startswith("#"):
                covered, paragraph = False, []
            elif fence is None and line.strip() and not line.startswith("<!--"):
                # the paragraph just before a table or fence (a marker covers it across its caption)
                paragraph = paragraph + [line] if k > 0 and lines[k - 1].strip() else [line]
            out.append(line)
            k += 1
        if self.write:
            text = "\n".join(out)
            if text != md.read_text(encoding="utf-8"):
                md.write_text(text, encoding="utf-8")

    def generated(self, m, have, where):
        name, file, table = m[1], m[2], m[3]
        text = self.text_of(name, file, where).rstrip("\n").split("\n")
        if table:
            self.counts["tables"] += 1
            tables = md_tables(text)
            if int(table) > len(tables):
                raise LookupError(f"{name}:{file} holds {len(tables)} tables, not {table}")
            return tables[int(table) - 1]
        self.counts["blocks"] += 1
        if not have or not have[0].startswith("```"):
            raise LookupError("a generated block must be a ``` fence")
        return [have[0]] + text + ["```"]

    def inline(self, line, where):
        def one(m):
            value, name, file, path, fmt, scale = m.groups()
            self.counts["figures"] += 1
            try:
                v = self.value_of(name, file, path, where)
                if scale:
                    v = v * float(scale.strip()[1:])
                want = format(v, fmt.strip()) if fmt.strip() else str(v)
            except (LookupError, ValueError, TypeError, IndexError, KeyError) as e:
                self.fail(where, f"{name}:{file}:{path}: {e}")
                return m[0]
            if want != value:
                if self.write:
                    print(f"check_docs: {where}: {value} → {want} ({name}:{file}:{path})")
                    return m[0].replace(value, want, 1)
                self.fail(where, f"says {value}, {name}:{file}:{path} is {want}")
            return m[0]

        return INLINE.sub(one, line)


def strip_marked(row):
    """The row without inline-checked figures and code spans (names, defaults, versions)."""
    return re.sub(r"`[^`]*`", "", INLINE.sub("", row))


def dated(paragraph):
    return any(COMMIT.search(l) for l in paragraph)


def block_end(lines, k):
    """The line after the fence or table starting at k."""
    if k < len(lines) and lines[k].startswith("```"):
        j = k + 1
        while j < len(lines) and not lines[j].startswith("```"):
            j += 1
        return j + 1
    j = k
    while j < len(lines) and lines[j].startswith("|"):
        j += 1
    return j


def md_tables(lines):
    tables, k = [], 0
    while k < len(lines):
        if lines[k].startswith("|"):
            end = block_end(lines, k)
            tables.append(lines[k:end])
            k = end
        else:
            k += 1
    return tables


def differs(have, want, m):
    for j, (h, w) in enumerate(zip(have, want)):
        if h != w:
            return (f"line {j + 1} of the block differs from {m[1]}:{m[2]}:\n  doc: {h}\n  run: {w}\n"
                    f"  (regenerate: tools/check_docs.py --write --run {m[1]}=DIR FILE)")
    return f"the block has {len(have)} lines, {m[1]}:{m[2]} gives {len(want)}"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("files", nargs="+", type=pathlib.Path)
    ap.add_argument("--run", action="append", default=[], metavar="NAME=DIR")
    ap.add_argument("--write", action="store_true")
    a = ap.parse_args()
    runs = {}
    for r in a.run:
        name, _, d = r.partition("=")
        runs[name] = pathlib.Path(d).resolve()
    docs = Docs(runs, a.write)
    for md in a.files:
        docs.check(md)
    for f in docs.failures:
        print(f"check_docs: {f}", file=sys.stderr)
    if docs.failures:
        sys.exit(1)
    c = docs.counts
    print(f"check_docs: {len(a.files)} files: {c['blocks']} quoted outputs and {c['tables']} tables "
          f"equal their runs', {c['figures']} inline figures read from them, {c['dated']} dated blocks")


if __name__ == "__main__":
    main()
