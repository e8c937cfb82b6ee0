#!/usr/bin/env bash
# Runs a transfer example as a user would: photos of the Pose2Sim man (frame 0 of his videos,
# taken out with gst-launch-1.0) and the CMU walk 02_01 -> his target profile and a video of him
# walking; then checks what the user would notice: the video plays, has the walk's length in
# frames and seconds at 30 frames/s and the asked size, shows him (not just the empty room),
# progress was printed and reached 100%; and bad input gives one error line naming the file,
# status 1, no traceback and no half-written output.
# Usage: test_transfer.sh OUT_DIR mp4|webm PHOTOS COMMAND...   (COMMAND: the example, e.g. python3 transfer.py)
set -uo pipefail
out=$1 format=$2 photos=$3
shift 3
cmd=("$@")
data=${ACTIONTRANSFER_DATA:-$(dirname "$0")/../../shared/data}
videos=$data/multiview/pose2sim_single/videos
motion=$data/mocap/cmu/02_01.bvh
[ -f "$motion" ] && [ -f "$videos/cam02.mp4" ] || { echo "SKIP: no shared data in $data (ACTIONTRANSFER_DATA)"; exit 77; }
[ -f "${ACTIONTRANSFER_POSE_MODELS:-}/blazepose-full.pb" ] || { echo "SKIP: no pose models (ACTIONTRANSFER_POSE_MODELS)"; exit 77; }
rm -rf "$out" && mkdir -p "$out" || exit 1
fail() { echo "FAIL: $*"; exit 1; }

# The photos: the first frame of cam02 (the main view) and cam01. pngenc snapshot=true may still
# encode a frame or two more, so each goes to a file of its own and the first is kept.
list=()
for cam in cam02 cam01; do
  [ ${#list[@]} -lt "$photos" ] || break
  gst-launch-1.0 -q filesrc location="$videos/$cam.mp4" ! decodebin ! videoconvert ! pngenc snapshot=true \
    ! multifilesink location="$out/${cam}_%d.png" || fail "cannot take frame 0 of $cam.mp4"
  list+=("$out/${cam}_0.png")
done

video=$out/walk.$format
start=$(date +%s%N)
"${cmd[@]}" --size 180x320 "${list[@]}" "$motion" "$video" > "$out/stdout" 2> "$out/stderr"
status=$?
seconds=$(awk -v a="$start" -v b="$(date +%s%N)" 'BEGIN { printf "%.1f", (b - a) / 1e9 }')
cat "$out/stdout" "$out/stderr"
[ $status -eq 0 ] || fail "the example failed (status $status)"
echo "the transfer took $seconds s"
grep -qE 'CRITICAL|Traceback' "$out/stderr" && fail "criticals or a traceback on stderr"

# Progress: lines (stdout is a file here), rising, about twice a second, ending at 100%. How many
# lines twice a second gives depends on how long the video step ran on this machine (the whole run
# less the target step); a fast machine renders this short walk in a second or two. The first
# report may come before the duration is known, so it may have no percentage.
grep '^progress:' "$out/stdout" | grep -oE '[0-9]+%' | tr -d % > "$out/percent"
target_seconds=$(sed -n 's/^target: done in \([0-9.]*\) s$/\1/p' "$out/stdout")
[ -n "$target_seconds" ] || fail "no 'target: done in N s' line"
video_seconds=$(awk -v a="$seconds" -v b="$target_seconds" 'BEGIN { printf "%.1f", a - b }')
need=$(awk -v s="$video_seconds" 'BEGIN { print (s > 3.5) ? 3 : (s > 2) ? 2 : 1 }')
lines=$(wc -l < "$out/percent")
echo "the video step took about $video_seconds s: $lines progress lines with a percentage (at least $need)"
[ "$lines" -ge "$need" ] || fail "$lines progress lines in $video_seconds s, fewer than $need"
[ "$(tail -1 "$out/percent")" = 100 ] || fail "the progress did not reach 100%"
sort -n -c "$out/percent" || fail "the progress went backwards"

# The video: complete (no .part left), plays, and is as long as the walk at 30 frames/s.
[ -s "$video" ] || fail "no $video"
[ -e "$out/.walk.$format.part" ] && fail "the unfinished .part file is left"
bvh_frames=$(tr -d '\r' < "$motion" | grep -m1 '^Frames:' | awk '{print $2}')
frame_time=$(tr -d '\r' < "$motion" | grep -m1 '^Frame Time:' | awk '{print $3}')
expected=$(awk -v n="$bvh_frames" -v t="$frame_time" 'BEGIN { printf "%d", n * t * 30 + 0.5 }')
said=$(sed -n "s|^$video: \([0-9]*\) frames$|\1|p" "$out/stdout")
[ -n "$said" ] || fail "no final 'N frames' line"
gst-discoverer-1.0 "$video" > "$out/discoverer" 2>&1 || { cat "$out/discoverer"; fail "gst-discoverer-1.0 cannot read $video"; }
grep -q 'Width: 180' "$out/discoverer" && grep -q 'Height: 320' "$out/discoverer" || fail "not 180x320"
grep -q 'Frame rate: 30/1' "$out/discoverer" || fail "not 30 frames/s"
duration=$(sed -n 's/^ *Duration: \([0-9]*\):\([0-9]*\):\([0-9.]*\)$/\1 \2 \3/p' "$out/discoverer" | awk '{print $1 * 3600 + $2 * 60 + $3}')
mkdir -p "$out/frames"
gst-launch-1.0 -q filesrc location="$video" ! decodebin ! videoconvert ! pngenc ! multifilesink location="$out/frames/%03d.png" ||
  fail "$video does not decode"
decoded=$(ls "$out/frames" | wc -l)
echo "$bvh_frames poses at 1/$frame_time s -> $expected frames expected; said $said, decoded $decoded, $duration s"
[ "$decoded" -eq "$said" ] || fail "$decoded frames decoded, the example said $said"
[ $((decoded - expected)) -ge -1 ] && [ $((decoded - expected)) -le 1 ] || fail "$decoded frames, not about $expected"
awk -v d="$duration" -v n="$decoded" 'BEGIN { exit !(d > n / 30 - 0.05 && d < n / 30 + 0.05) }' || fail "$duration s for $decoded frames"

# The profile, and the man in the middle frame: pixels unlike the empty room he is rendered over.
for f in profile.json texture.png background.png; do [ -s "$out/walk.target/$f" ] || fail "no $f in the profile"; done
middle=$(printf '%03d' $((decoded / 2)))
gray() { gst-launch-1.0 -q filesrc location="$1" ! decodebin ! videoconvert ! videoscale \
  ! video/x-raw,format=GRAY8,width=180,height=320 ! filesink location="$2"; }
gray "$out/frames/$middle.png" "$out/middle.gray" && gray "$out/walk.target/background.png" "$out/room.gray" || fail "cannot compare"
share=$(/usr/bin/python3 -c 'import sys; a, b = (open(f, "rb").read() for f in sys.argv[1:]); print(round(100 * sum(abs(x - y) > 40 for x, y in zip(a, b)) / len(a), 1))' \
  "$out/middle.gray" "$out/room.gray")
echo "the body covers about $share% of frame $middle ($out/frames/$middle.png)"
awk -v s="$share" 'BEGIN { exit !(s > 1 && s < 40) }' || fail "frame $middle differs from the room on $share% of its pixels"

# Bad input: one line on stderr naming the file, status 1, no traceback, no output left.
gst-launch-1.0 -q videotestsrc num-buffers=1 pattern=solid-color foreground-color=0xff404040 ! video/x-raw,width=640,height=480 \
  ! pngenc ! filesink location="$out/empty.png"
head -c 3000 "$motion" > "$out/broken.bvh"
echo "not a photo" > "$out/notes.jpg"
bad() {  # [--keep-profile] PATTERN ARGS...
  local keep=0 pattern err
  [ "$1" = --keep-profile ] && keep=1 && shift
  pattern=$1
  shift
  "${cmd[@]}" --size 180x320 "$@" > /dev/null 2> "$out/bad.err"
  local got=$?
  err=$(cat "$out/bad.err")
  echo "[status $got] $err"
  [ $got -eq 1 ] || fail "status $got, not 1, for: $*"
  [ "$(wc -l < "$out/bad.err")" -eq 1 ] || fail "not one line on stderr for: $*"
  grep -qE -- "$pattern" "$out/bad.err" || fail "the error does not say '$pattern'"
  [ $keep = 1 ] && rm -rf "$out/bad/x.target"  # the fit, stopped late, may finish the profile: complete, not half-written
  [ -z "$(ls -A "$out/bad" 2>/dev/null)" ] || fail "output left behind: $(ls -A "$out/bad")"
}
mkdir -p "$out/bad"
bad "error: $out/nosuch.png: no such file" "$out/nosuch.png" "$motion" "$out/bad/x.$format"
bad "error: $out/broken.bvh:[0-9]+: truncated BVH" "${list[0]}" "$out/broken.bvh" "$out/bad/x.$format"
bad "error: $out/empty.png: nobody found in the photo" "$out/empty.png" "$motion" "$out/bad/x.$format"
bad "error: $out/notes.jpg: " "${list[0]}" "$out/notes.jpg" "$motion" "$out/bad/x.$format"
bad "error: $out/nowhere/x.$format: no such folder" "${list[0]}" "$motion" "$out/nowhere/x.$format"
# A graph that gives nothing for the limit is given up. The limit is far below the time any step
# takes to give its first output on any machine (the pose models' loading, the target's fit), so the
# watchdog fires whatever the CPU; a limit near a step's duration made this depend on the machine.
ACTIONTRANSFER_STALL_SECONDS=0.05 bad --keep-profile "error: .*nothing came out for [0-9.]+ s: given up" "${list[0]}" "$motion" \
  "$out/bad/x.$format"
echo "ok"
