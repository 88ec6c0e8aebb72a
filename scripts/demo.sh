#!/usr/bin/env bash
# Installs what is missing, builds, and runs `sketchanim demo` (writes ./sketchanim-demo/).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DSKETCHANIM_TESTS=OFF -DSKETCHANIM_BENCH=OFF
cmake --build build -j"$(nproc 2>/dev/null || echo 2)" --target sketchanim
build/sketchanim --verbose demo --out "${1:-sketchanim-demo}"
