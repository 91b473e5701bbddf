#!/usr/bin/env bash
# Renders the interactive Bevy example in a virtual X display and saves a PNG of frame N.
#
#   scripts/screenshot.sh [PATH.png] [FRAMES]      (defaults: out/bevy_teleop.png, 180)
#
# Installs what a real window needs on Debian/Ubuntu (Xvfb, Mesa's Vulkan/GL drivers: renders
# on llvmpipe/lavapipe, no GPU needed), then runs
#   cargo run --features bevy_render --example bevy_teleop -- --screenshot PATH --frames N
# under xvfb-run. The scripted hand ramps into the wall (as assets/scenarios/wall_5m.toml) at
# 1/60 s of simulated time per frame, so frame 180 (3 s) shows steady contact.
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-out/bevy_teleop.png}"
frames="${2:-180}"
mkdir -p "$(dirname "$out")"
rm -f "$out"

pkgs=(xvfb xauth mesa-vulkan-drivers libgl1-mesa-dri libxkbcommon-x11-0)
missing=()
for p in "${pkgs[@]}"; do
    dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
if [ "${#missing[@]}" -gt 0 ]; then
    sudo=""
    [ "$(id -u)" -eq 0 ] || sudo="sudo"
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y "${missing[@]}"
fi

cargo build --features bevy_render --example bevy_teleop
# Software Vulkan (lavapipe) through Mesa; WGPU picks it up from the ICD loader.
xvfb-run -a -s "-screen 0 1280x720x24" \
    cargo run --features bevy_render --example bevy_teleop -- \
    --screenshot "$out" --frames "$frames"
test -s "$out"
echo "screenshot: $out"
