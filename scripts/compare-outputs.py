#!/usr/bin/env python3
"""Compares two output folders file by file, provenance aside: the same
files, byte for byte, except what records when and by which build they
were made (a JSON file's `provenance` and timings, a camera file's
`calibration_time`, the report's creation time, and the content hashes of
inputs that hold such records), and PDFs by their pages rendered (the PDF
writer orders a page's resources differently run to run).

    scripts/compare-outputs.py BEFORE AFTER    # exit 1 when they differ
"""
import json, os, re, subprocess, sys, tempfile

VOLATILE = {"provenance", "created", "processing_s", "frames_per_second",
            "calibration_time", "seconds", "elapsed_s", "wall_s"}
STAMP = re.compile(rb"(calibration_time[^\n]*|\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ|tracker \d+\.\d+\.\d+ \([0-9a-f]+\))")
HASH = re.compile(r"^[0-9a-f]{16}-\d+$")


def clean(v, key=""):
    if isinstance(v, dict):
        return {k: clean(x, k) for k, x in v.items() if k not in VOLATILE}
    if isinstance(v, list):
        return [clean(x) for x in v]
    # The hash of an input that records its own making (a camera file,
    # a run's summary) changes with that record: its length does not.
    if isinstance(v, str) and HASH.match(v) and not key.startswith("video"):
        return v.split("-")[1]
    return v


def pages(path):
    with tempfile.TemporaryDirectory() as d:
        subprocess.run(["pdftoppm", "-r", "40", "-png", path, f"{d}/p"], check=True)
        return [open(os.path.join(d, f), "rb").read() for f in sorted(os.listdir(d))]


def same(a, b, name):
    da, db = open(a, "rb").read(), open(b, "rb").read()
    if da == db:
        return True
    if name.endswith(".json"):
        try:
            return clean(json.loads(da)) == clean(json.loads(db))
        except ValueError:
            return False
    if name.endswith(".pdf"):
        return pages(a) == pages(b)
    if name.endswith((".yml", ".yaml", ".html", ".csv", ".txt", ".toml", ".md", ".svg")):
        return STAMP.sub(b"", da) == STAMP.sub(b"", db)
    return False


def files(root):
    return {os.path.relpath(os.path.join(r, f), root)
            for r, _, fs in os.walk(root) for f in fs}


def main():
    a, b = sys.argv[1], sys.argv[2]
    fa, fb = files(a), files(b)
    bad = [f"only in {a}: {f}" for f in sorted(fa - fb)]
    bad += [f"only in {b}: {f}" for f in sorted(fb - fa)]
    bad += [f"differs: {f}" for f in sorted(fa & fb)
            if not same(os.path.join(a, f), os.path.join(b, f), f)]
    for line in bad:
        print(line)
    print(f"{len(fa & fb)} files compared, {len(bad)} differences")
    sys.exit(1 if bad else 0)


main()
