#!/usr/bin/env bash
# Renders a campaign's report.html in headless Chromium to a PNG, to look at
# it as a reader's browser shows it. With no argument it builds a small
# synthetic campaign first. Installs Debian's chromium when it is missing
# (not part of scripts/setup.sh: the tests do not need it).
#   scripts/render-report.sh [REPORT_HTML] [OUT_PNG]
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
if ! command -v chromium >/dev/null 2>&1; then
  echo "render-report: installing chromium" >&2
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends chromium >/dev/null
fi
report=${1:-}
out=${2:-target/report.png}
if [ -z "$report" ]; then
  cargo build --release --locked -q
  work=target/render-report
  rm -rf "$work"
  target/release/tracker synth "$work/c" --runs a15c18t135,a18c30t150,a15c24t150 --duration 15 \
    --leadin 1.5 --stills 3 --handheld 0 --quiet
  target/release/tracker batch "$work/c" --out "$work/r" --quiet > /dev/null || true
  report="$work/r/report.html"
fi
[ -f "$report" ] || { echo "render-report: no such file: $report" >&2; exit 2; }
profile=$(mktemp -d)
trap 'rm -rf "$profile"' EXIT
# The flags keep Chromium off the network this machine does not have.
flags=(--headless --no-sandbox --disable-gpu --disable-quic --no-first-run
  --disable-background-networking --disable-component-update --disable-sync
  --hide-scrollbars --user-data-dir="$profile")
# First the page's whole height, however long: a copy of the report that
# writes it into its title once laid out, read back from the DOM.
probe="$profile/probe.html"
sed 's|</body>|<script>addEventListener("load",()=>{document.title="height:"+document.documentElement.scrollHeight})</script></body>|' \
  "$report" > "$probe"
height=$(chromium "${flags[@]}" --window-size=1280,800 --dump-dom "file://$probe" 2>/dev/null |
  sed -n 's|.*<title>height:\([0-9]*\)</title>.*|\1|p' | head -1)
height=${height:-6000}
chromium "${flags[@]}" --window-size=1280,"$height" \
  --screenshot="$(realpath -m "$out")" "file://$(realpath "$report")" 2>/dev/null
echo "rendered $report (1280 x $height px, the whole page) into $out"
