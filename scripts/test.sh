#!/usr/bin/env bash
# Runs all of tracker's tests. The tests build in release mode, sharing one
# build with scripts/demo.sh (polars and opencv compile once).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
cargo test --release --locked "$@"
# Older readers: every Parquet table read back with pyarrow 14.
scripts/check-parquet.sh
# The Slurm recipe on a real one-node Slurm cluster (about 1.5 min).
scripts/slurm-test.sh
# The V4L2 camera source (cargo feature v4l) is not built by default; keep
# it compiling (there is no camera here to run it on).
cargo build --release --locked --features v4l
