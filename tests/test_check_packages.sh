#!/usr/bin/env bash
# scripts/check-packages finds what a machine with extra packages would hide: an element or a
# library from a package that is not in the list, an element that is not installed at all, and
# PyGObject or a typelib a Python script loads from a package that is not in the list.
# Usage: test_check_packages.sh BUILD_DIR
set -uo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=$(cd "${1:?usage: test_check_packages.sh BUILD_DIR}" && pwd)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail=0
check() {  # NAME EXPECTED_STATUS PATTERN: runs the check with the environment set by the caller
  local name=$1 want=$2 pattern=$3 got
  out=$("$root/scripts/check-packages" "$build" 2>&1); got=$?
  if [ "$got" -ne "$want" ] || ! grep -qE -- "$pattern" <<< "$out"; then
    echo "FAIL check-packages $name: status $got (wanted $want), output:"; echo "$out"; fail=1
  else
    echo "ok   check-packages $name"
  fi
}
"$root/scripts/check-packages" --print-packages > "$tmp/all"
grep -vx 'gstreamer1.0-plugins-good' "$tmp/all" > "$tmp/no-good"
grep -vx 'gstreamer1.0-plugins-bad' "$tmp/all" > "$tmp/no-bad"
grep -v '^libopencv' "$tmp/all" > "$tmp/no-opencv"
mkdir -p "$tmp/src"
echo 'videotestsrc num-buffers=1 ! vp8enc deadline=1 ! fakesink' > "$tmp/src/a.launch"
export CHECK_MEDIA="" CHECK_BINARIES="$build/tools/actiontransfer" CHECK_SOURCES="$tmp/src"

CHECK_PACKAGES_LIST=$tmp/all check "listed-element-passes" 0 '^ok   packages: 3 elements'
CHECK_PACKAGES_LIST=$tmp/no-good check "element-outside-the-list" 1 'element vp8enc .*add gstreamer1.0-plugins-good'
# A pipeline built from C++ string pieces, as the CLI does.
printf '%s\n' 'std::string line = "filesrc location=" + file + " ! qtdemux ! h264parse ! fakesink";' > "$tmp/src/b.cpp"
CHECK_PACKAGES_LIST=$tmp/no-bad check "element-in-a-cpp-string" 1 'element h264parse .*add gstreamer1.0-plugins-bad'
echo 'filesrc location=x ! nosuchdecoder ! fakesink' > "$tmp/src/c.launch"
CHECK_PACKAGES_LIST=$tmp/all check "element-not-installed" 1 'element nosuchdecoder .*not installed'
rm "$tmp/src/b.cpp" "$tmp/src/c.launch"
CHECK_PACKAGES_LIST=$tmp/no-opencv check "library-outside-the-list" 1 'libopencv_.*add libopencv'
# A Python script through PyGObject: gi and the Gst typelib must come from listed packages.
printf '%s\n' '#!/usr/bin/python3' 'import gi' 'gi.require_version("Gst", "1.0")' 'from gi.repository import Gst' > "$tmp/src/d.py"
grep -vx 'python3-gi' "$tmp/all" > "$tmp/no-gi"
grep -vx 'gir1.2-gstreamer-1.0' "$tmp/all" > "$tmp/no-gir"
CHECK_PACKAGES_LIST=$tmp/all check "python-gi-listed-passes" 0 '^ok   packages: 1 Python script'
CHECK_PACKAGES_LIST=$tmp/no-gi check "python-gi-outside-the-list" 1 'd.py imports gi .*add python3-gi'
CHECK_PACKAGES_LIST=$tmp/no-gir check "typelib-outside-the-list" 1 'd.py loads the typelib Gst-1.0.*add gir1.2-gstreamer-1.0'
rm "$tmp/src/d.py"
# decodebin's choice for a video it plays: H.264 needs the FFmpeg decoders (gstreamer1.0-libav).
gst-launch-1.0 -q videotestsrc num-buffers=5 ! video/x-raw,width=64,height=64 ! x264enc ! h264parse ! mp4mux ! \
  filesink location="$tmp/h264.mp4" > /dev/null 2>&1
grep -vx 'gstreamer1.0-libav' "$tmp/all" > "$tmp/no-libav"
CHECK_MEDIA="$tmp/h264.mp4" CHECK_PACKAGES_LIST=$tmp/no-libav check "decoder-outside-the-list" 1 'element avdec_h264 .*add gstreamer1.0-libav'
exit $fail
