#!/usr/bin/env bash
# Runs all of tracker's tests. The tests build in release mode, sharing one
# build with scripts/demo.sh (polars and opencv compile once).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
# The later checks' own set-up (the Slurm packages, the two Python
# environments) waits on the network and the disk, not the cores: it runs
# while the tests build and run.
mkdir -p target
scripts/slurm-test.sh --prepare > target/prepare-slurm.log 2>&1 &
slurm_prep=$!
scripts/check-parquet.sh --prepare > target/prepare-parquet.log 2>&1 &
parquet_prep=$!
prepared() {
  if ! wait "$1"; then
    echo "test.sh: preparing for $2 failed:" >&2
    cat "$3" >&2
    exit 1
  fi
}
cargo test --release --locked "$@"
# Older readers: every Parquet table read back with pyarrow 14.
prepared "$parquet_prep" check-parquet.sh target/prepare-parquet.log
scripts/check-parquet.sh
# The Slurm recipe on a real one-node Slurm cluster (about 1.5 min).
prepared "$slurm_prep" slurm-test.sh target/prepare-slurm.log
scripts/slurm-test.sh
# The V4L2 camera source (cargo feature v4l) is not built by default; keep
# it compiling (there is no camera here to run it on).
cargo build --release --locked --features v4l
