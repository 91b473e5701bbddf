#!/usr/bin/env bash
# Renders every windowed Bevy example in a virtual X display into docs/gallery/*.png (issue 24).
#
#   scripts/gallery.sh [OUT_DIR]      (default docs/gallery)
#
# Installs what a real window needs on Debian/Ubuntu (Xvfb, Mesa's Vulkan/GL drivers: renders on
# llvmpipe/lavapipe, no GPU needed), builds the examples with the renderer (feature
# `bevy_render`; several minutes cold), and runs each with `--screenshot PATH --frames N` under
# xvfb-run: 1/60 s of simulated time per frame, each example's scripted operator, a PNG of frame
# N. Look at the pictures before committing them.
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-docs/gallery}"
mkdir -p "$out"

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

# name:frames — the one-axis rig against the wall (3 s), the gantry at the 45° wall (4 s), the
# gantry pushing a box (5 s), the fleet (4 s).
shots=(bevy_teleop:180 bevy_gantry:240 bevy_box_push:300 bevy_fleet:240)
examples=()
for s in "${shots[@]}"; do examples+=(--example "${s%%:*}"); done
cargo build --features bevy_render "${examples[@]}"
for s in "${shots[@]}"; do
    name="${s%%:*}"
    frames="${s##*:}"
    rm -f "$out/$name.png"
    xvfb-run -a -s "-screen 0 1280x720x24" \
        cargo run --features bevy_render --example "$name" -- \
        --screenshot "$out/$name.png" --frames "$frames"
    test -s "$out/$name.png"
    echo "gallery: $out/$name.png"
done
