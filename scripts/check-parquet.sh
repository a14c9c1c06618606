#!/usr/bin/env bash
# Reads every table tracker writes with two Python stacks, the oldest
# pyarrow that installs here (14.0.2, with pandas 2.1) and the current
# pyarrow and pandas (virtual environments under target/), on a small
# synthetic campaign whose campaign file carries metadata and a run of
# unknown design. Checks that every Parquet column carries its description
# (field metadata from docs/outputs.md), that no column is unsigned (in
# pyarrow or in pandas), and that each CSV agrees with its Parquet twin in
# columns, types and values. Run by scripts/test.sh after the tests;
# `--prepare` only makes the two environments (scripts/test.sh does that
# while the tests build).
set -euo pipefail
cd "$(dirname "$0")/.."
bin=target/release/tracker
envs=("target/pyarrow-14:pyarrow==14.0.2 numpy<2 pandas==2.1.4" "target/pyarrow-current:pyarrow pandas")
make_env() {
  local venv=${1%%:*}
  if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
    # shellcheck disable=SC2086
    "$venv/bin/pip" install -q ${1#*:}
  fi
}
if [ "${1:-}" = --prepare ]; then
  for e in "${envs[@]}"; do make_env "$e"; done
  exit 0
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
$bin synth "$work/c" --runs a15c18t135,a18c30t150,a15c24t145 --duration 10.5 --fps 15 --leadin 1 \
  --stills 2 --handheld 0 --capacitance --quiet
# The same campaign as a lab lays it out: a campaign file with a second
# name, metadata, and one run whose design is not given.
cp "$work/c/runs/a15c18t135.mp4" "$work/c/runs/trial9.mp4"
cat > "$work/c/campaign.toml" <<'TOML'
rig = "calibration/rig.toml"
stills = "calibration/frames"
[[run]]
video = "runs/a15c18t135.mp4"
voltage = "voltage/a15c18t135.csv"
operator = "jk"
date = 2026-12-01
[[run]]
video = "runs/a18c30t150.mp4"
operator = "am"
temperature_C = 22.5
[[run]]
video = "runs/a15c24t145.mp4"
[[run]]
video = "runs/trial9.mp4"
TOML
$bin batch "$work/c" --out "$work/r" --quiet > /dev/null
$bin model grid --out "$work/m" > /dev/null
$bin selfsense fit "$work/r" --quiet > /dev/null 2>&1
$bin selfsense predict "$work/c/capacitance/a15c18t135.csv" --map "$work/r/selfsense/map.json" \
  --out "$work/s" --quiet > /dev/null
for e in "${envs[@]}"; do
  make_env "$e"
  venv=${e%%:*}
  "$venv/bin/python" - "$work" <<'PY'
import math, pathlib, sys
import pandas, pyarrow, pyarrow.csv as pc, pyarrow.parquet as pq
files = sorted(pathlib.Path(sys.argv[1]).rglob("*.parquet"))
assert files, "no Parquet files written"
twins = 0
for f in files:
    t = pq.read_table(f)
    assert t.num_rows > 0, f
    # Every column carries its description from docs/outputs.md.
    bare = [fl.name for fl in t.schema if b"description" not in (fl.metadata or {})]
    assert not bare, f"{f}: columns without a description: {bare}"
    # Counts and indices are signed: a difference never wraps.
    unsigned = [fl.name for fl in t.schema if pyarrow.types.is_unsigned_integer(fl.type)]
    assert not unsigned, f"{f}: unsigned columns: {unsigned}"
    df = pandas.read_parquet(f)
    wraps = [c for c in df.columns if df[c].dtype.kind == "u"]
    assert not wraps, f"{f}: unsigned in pandas: {wraps}"
    # The CSV twin read with the Parquet file's types: the same columns,
    # rows and values (a value that does not parse as its type fails).
    c = f.with_suffix(".csv")
    if not c.exists():
        continue
    types = {fl.name: fl.type for fl in t.schema}
    s = pc.read_csv(c, convert_options=pc.ConvertOptions(column_types=types, strings_can_be_null=True))
    assert s.column_names == t.column_names, f"{c}: columns {s.column_names} against {t.column_names}"
    assert s.num_rows == t.num_rows, f"{c}: {s.num_rows} rows against {t.num_rows}"
    for n in t.column_names:
        for i, (x, y) in enumerate(zip(t.column(n).to_pylist(), s.column(n).to_pylist())):
            if isinstance(x, float) and isinstance(y, float):
                assert math.isclose(x, y, rel_tol=1e-12, abs_tol=1e-12), f"{c}:{n} row {i}: {x} against {y}"
            else:
                assert x == y or (x in (None, "") and y in (None, "")), f"{c}:{n} row {i}: {x!r} against {y!r}"
    twins += 1
camp = pandas.read_parquet(pathlib.Path(sys.argv[1]) / "r/campaign.parquet")
assert [x if isinstance(x, str) else None for x in camp["operator"][:3]] == ["jk", None, "am"], camp["operator"]
assert camp["a_mm"].isna().tolist() == [False, False, False, True], camp["a_mm"]
print(f"pyarrow {pyarrow.__version__}, pandas {pandas.__version__}: {len(files)} Parquet tables, every column described, "
      f"no unsigned one; {twins} CSV twins agree in columns, types and values")
PY
done
