#!/usr/bin/env bash
# Runs the C embedding example as an application would be run: the plugin found through
# GST_PLUGIN_PATH, skeletons in, RGBA frames out; and its error path (a body model that is not there).
set -uo pipefail
exe=$1 out=$2
# Without the MakeHuman assets in the data folder the build makes no body model: nothing to embed.
[ -f "${ACTIONTRANSFER_MODEL:-}" ] || { echo "SKIP: no body model at '${ACTIONTRANSFER_MODEL:-}' (the data folder's MakeHuman assets)"; exit 77; }
result=$("$exe" 20 "$out/embed_middle.ppm" 2>&1) || { echo "FAIL: the example failed: $result"; exit 1; }
echo "$result"
echo "$result" | grep -q "^20 skeletons in, 20 frames out" || { echo "FAIL: not one frame per skeleton"; exit 1; }
share=$(echo "$result" | sed -n 's/.*the body on \([0-9.]*\)%.*/\1/p')
awk -v s="$share" 'BEGIN { exit !(s > 2 && s < 60) }' || { echo "FAIL: the body covers $share% of the frames"; exit 1; }
[ -s "$out/embed_middle.ppm" ] || { echo "FAIL: no picture"; exit 1; }
error=$(ACTIONTRANSFER_EXAMPLE_MODEL=/no/such/model.atbm "$exe" 5 2>&1) && { echo "FAIL: a missing model was not an error"; exit 1; }
echo "$error"
echo "$error" | grep -q "/no/such/model.atbm" || { echo "FAIL: the error does not name the model"; exit 1; }
echo "$error" | grep -q "CRITICAL" && { echo "FAIL: GStreamer criticals on the error path"; exit 1; }
echo "ok"
