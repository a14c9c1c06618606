#!/usr/bin/env bash
# The main job on an embedded default: synthesise a small campaign (calibration
# frames, one bi-stable and one mono-stable run) into datasets/demo/.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
cargo build --release --locked
bin=target/release/tracker
demo=datasets/demo

echo "== synthesise a small campaign into $demo"
rm -rf "$demo"
$bin synth "$demo" --runs a15c18t135,a18c30t150 --duration 15 --leadin 1.5 --stills 3 --handheld 16
echo
echo "made:"
find "$demo" -type f | sort | sed 's/^/  /'
