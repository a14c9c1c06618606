#!/usr/bin/env bash
# Runs all of tracker's tests. The tests build in release mode, sharing one
# build with scripts/demo.sh (polars and opencv compile once).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
cargo test --release --locked "$@"
# Older readers: every Parquet table read back with pyarrow 14.
scripts/check-parquet.sh
