#!/usr/bin/env bash
# Render a demo report in headless Chromium and save a full-page screenshot, to check that report.html
# displays on its own (no network, figures embedded).
#   tools/screenshot-report.sh [REPORT_HTML] [OUTPUT_PNG] [HEIGHT_PX]
# Needs Debian's chromium (apt-get install chromium); the project itself does not.
set -euo pipefail
report=$(realpath "${1:-aerofdi-demo/report.html}")
output=${2:-report-screenshot.png}
height=${3:-6000}
browser=$(command -v chromium || command -v chromium-browser || true)
if [ -z "$browser" ]; then
  echo "chromium not found: apt-get install chromium" >&2
  exit 2
fi
profile=$(mktemp -d)
trap 'rm -rf "$profile"' EXIT
"$browser" --headless --no-sandbox --disable-gpu --disable-quic --no-first-run \
  --disable-background-networking --disable-component-update --disable-sync \
  --user-data-dir="$profile" --hide-scrollbars --window-size=1280,"$height" \
  --screenshot="$(realpath -m "$output")" "file://$report" 2>/dev/null
echo "wrote $output"
