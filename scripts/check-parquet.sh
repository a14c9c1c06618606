#!/usr/bin/env bash
# Reads every Parquet table tracker writes with the oldest pyarrow that
# installs here (14.0.2, in a virtual environment under target/), so that
# older readers keep opening them, and checks that every column carries its
# description (field metadata from docs/outputs.md). Run by scripts/test.sh after the tests.
set -euo pipefail
cd "$(dirname "$0")/.."
bin=target/release/tracker
venv=target/pyarrow-14
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install -q "pyarrow==14.0.2" "numpy<2"
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
$bin synth "$work/c" --runs a15c18t135,a18c30t150 --duration 10.5 --fps 15 --leadin 1 \
  --stills 2 --handheld 0 --quiet
$bin batch "$work/c" --out "$work/r" --quiet
$bin model grid --out "$work/m" > /dev/null
"$venv/bin/python" - "$work" <<'PY'
import pathlib, sys
import pyarrow, pyarrow.parquet as pq
files = sorted(pathlib.Path(sys.argv[1]).rglob("*.parquet"))
assert files, "no Parquet files written"
for f in files:
    t = pq.read_table(f)
    assert t.num_rows > 0, f
    # Every column carries its description from docs/outputs.md.
    bare = [fl.name for fl in t.schema if b"description" not in (fl.metadata or {})]
    assert not bare, f"{f}: columns without a description: {bare}"
    # Counts and indices are signed: a difference never wraps.
    unsigned = [fl.name for fl in t.schema if pyarrow.types.is_unsigned_integer(fl.type)]
    assert not unsigned, f"{f}: unsigned columns: {unsigned}"
print(f"pyarrow {pyarrow.__version__} read {len(files)} Parquet tables, every column described, no unsigned one")
PY
