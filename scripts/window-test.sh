#!/bin/sh
# Runs the renderer's GLFW window test under a virtual X server (Debian's xvfb and xauth).
# Without a display the test skips itself; here it must run. Usage: scripts/window-test.sh [build-dir]
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$root/build}
if [ ! -x "$build/bin/test_render_window" ]; then
  cmake --build "$build" -j2 --target test_render_window
fi
command -v xvfb-run >/dev/null || { echo "window-test: xvfb-run not found (apt-get install xvfb xauth)" >&2; exit 1; }
out=$(xvfb-run -a -s "-screen 0 1024x768x24" "$build/bin/test_render_window" 2>&1) || { echo "$out"; exit 1; }
echo "$out"
# A skip under Xvfb means the window path was not tested: fail loudly.
if echo "$out" | grep -q "SKIPPED"; then echo "window-test: the window test skipped under Xvfb" >&2; exit 1; fi
# The interactive viewer, for a fixed number of frames.
if [ -x "$build/bin/comocap" ]; then
  avatars="$root/samples/data/avatars/human-male.glb,$root/samples/data/avatars/cryptovoxels_vrm0.vrm"
  xvfb-run -a -s "-screen 0 1024x768x24" "$build/bin/comocap" view --avatar "$avatars" --frames 60
  echo "window-test: comocap view ran 60 frames under Xvfb"
fi
