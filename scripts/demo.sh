#!/usr/bin/env bash
# The main job on an embedded default: synthesise a small campaign (calibration
# frames, one bi-stable and one mono-stable run, their class and angles from
# the physics model) into datasets/demo/, calibrate the camera, analyse both
# runs (angles, cycles, class, model beside them) and compare with the truth.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
cargo build --release --locked
bin=target/release/tracker
demo=datasets/demo

echo "== 1. synthesise a small campaign into $demo"
rm -rf "$demo"
$bin synth "$demo" --runs a15c18t135,a18c30t150 --duration 15 --leadin 1.5 --stills 3 --handheld 16

echo
echo "== 2. calibrate: the lens from the hand-held set, then the motion plane from the rig's stills"
$bin calibrate "$demo/calibration/handheld" --rig "$demo/calibration/handheld/rig.toml" --out "$demo/calibration/lens.yml"
echo
$bin calibrate "$demo/calibration/frames" --rig "$demo/calibration/rig.toml" \
  --intrinsics "$demo/calibration/lens.yml" --out "$demo/calibration/camera.yml"

echo
echo "== 3. analyse both runs: angle series, cycles, class, the model beside them"
for run in a15c18t135 a18c30t150; do
  overlay=""
  [ "$run" = a15c18t135 ] && overlay="--overlay"   # the tracking drawn on the video, for one run
  $bin analyse "$demo/runs/$run.mp4" --calib "$demo/calibration/camera.yml" \
    --rig "$demo/calibration/rig.toml" --out "$demo/results" $overlay
  echo
done
echo "   what was measured, drawn on every frame: $demo/results/a15c18t135/overlay.mp4"

echo "   the bi-stable run again from its motion alone (no voltage log): the same edges and class"
$bin analyse "$demo/runs/a15c18t135.mp4" --calib "$demo/calibration/camera.yml" \
  --rig "$demo/calibration/rig.toml" --out "$demo/results-motion" --no-voltage | head -2
echo

echo "== 4. the physics model over the campaign's grid"
$bin model grid --out "$demo/results/model" | head -12
echo "   ..."

echo
echo
echo "== 5. against the synthetic truth"
for run in a15c18t135 a18c30t150; do
  python3 - "$demo" "$run" <<'PY'
import csv, math, sys
d, run = sys.argv[1], sys.argv[2]
truth = list(csv.DictReader(open(f"{d}/truth/{run}.csv")))
got = list(csv.DictReader(open(f"{d}/results/{run}/angles.csv")))
err = [float(g["alpha_deg"]) - float(t["alpha_deg"]) for g, t in zip(got, truth) if g["ok"] == "true"]
rms = math.sqrt(sum(e * e for e in err) / len(err))
span = max(float(t["alpha_deg"]) for t in truth) - min(float(t["alpha_deg"]) for t in truth)
print(f"{run}: {len(got)} frames, {len(got) - len(err)} flagged, angle swing {span:.1f} deg, "
      f"error RMS {rms:.3f} deg, worst {max(map(abs, err)):.3f} deg")
PY
done
echo
echo "== 6. the whole campaign in one command (calibrates once, analyses every run, merges)"
$bin batch "$demo" --out "$demo/batch"
echo
echo "== 7. again: nothing to do"
time $bin batch "$demo" --out "$demo/batch" --quiet

echo
echo "outputs: $demo/batch/report.html (one self-contained page), campaign.{parquet,csv}, figures;"
echo "  $demo/calibration/camera.yml (+ .json, residuals and coverage figure);"
echo "  $demo/results/<run>/: angles.{parquet,csv}, markers.{parquet,csv}, cycles.{parquet,csv}, summary.json, track.json, angle.{png,svg,pdf} (and overlay.mp4 for a15c18t135);"
echo "  $demo/results/model/: predictions.{parquet,csv,png,svg,pdf}"
