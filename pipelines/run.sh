#!/usr/bin/env bash
# Runs every pipelines/*.launch with gst-launch-1.0 and checks the frame count of each output.
# Usage: pipelines/run.sh BUILD_DIR [OUT_DIR]   (data: $ACTIONTRANSFER_DATA, default ../shared/data)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build=$(cd "${1:?usage: run.sh BUILD_DIR [OUT_DIR]}" && pwd)
out=${2:-$build/pipelines-out}
mkdir -p "$out"
export DATA=${ACTIONTRANSFER_DATA:-$(cd "$here/../.." && pwd)/shared/data}
# The lines read the shared data (and the body model built from it): without it they cannot run,
# which meson counts as skipped (77), as the unit tests skip what needs the data.
if [ ! -d "$DATA/mocap/cmu" ] || [ ! -f "$build/tools/makehuman.atbm" ]; then
  echo "skip pipelines: no shared data at $DATA (set ACTIONTRANSFER_DATA) or no body model built"
  exit 77
fi
export OUT=$out
export GST_PLUGIN_PATH_1_0=$build/plugins
export GST_REGISTRY_1_0=$build/pipelines-registry.bin
export ACTIONTRANSFER_MODEL=${ACTIONTRANSFER_MODEL:-$build/tools/makehuman.atbm}
export ACTIONTRANSFER_PRIOR=${ACTIONTRANSFER_PRIOR:-$build/tools/pose_prior.json}
export ACTIONTRANSFER_POSE_MODELS=${ACTIONTRANSFER_POSE_MODELS:-$build/tools/models}
# Frames of a file: motion files through the CLI, videos decoded and counted.
frames_of() {
  case "$1" in
    *.mp4|*.webm|*.mkv|*.png)
      gst-launch-1.0 filesrc location="$1" ! decodebin ! fakesink silent=false -v 2>&1 | grep -c 'last-message = chain' ;;
    *) "$build/tools/actiontransfer" info "$1" --frames 2>&1 ;;
  esac
}
fail=0
for f in "$here"/*.launch; do
  name=$(basename "$f" .launch)
  line=$(grep -v '^#' "$f" | tr '\n' ' ' | envsubst '${DATA} ${OUT}')
  if ! timeout 400 gst-launch-1.0 -q $line > "$out/$name.log" 2>&1; then
    echo "FAIL $name: gst-launch failed"; cat "$out/$name.log"; fail=1; continue
  fi
  while read -r _ _ file frames; do
    got=$(frames_of "$out/$file") || true
    if [ "$got" != "$frames" ]; then echo "FAIL $name: $file has '$got' frames, expected $frames"; fail=1
    else echo "ok   $name: $file, $frames frames"; fi
  done < <(grep '^# expect:' "$f")
done
exit $fail
