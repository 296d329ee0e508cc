#!/usr/bin/env bash
# Builds the OctoMap reference tool (scripts/octomap/octomap_reference.cpp)
# against the system OctoMap (Debian liboctomap-dev, 1.9.7).
# Usage (from the repository root): bash scripts/octomap/build.sh
# The binary goes to $OUT if set (inside it, if it is a directory), else
# target/octomap_reference (relative paths are relative to the repo root).
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
cd "$root"

dpkg -s liboctomap-dev >/dev/null 2>&1 || (apt-get update -qq && apt-get install -y -qq liboctomap-dev)

out="${OUT:-target/octomap_reference}"
# If OUT names an existing directory, put the binary inside it.
if [ -d "$out" ]; then out="${out%/}/octomap_reference"; fi
mkdir -p "$(dirname "$out")"
g++ -O2 -std=c++17 "$here/octomap_reference.cpp" $(pkg-config --cflags --libs octomap) -o "$out"
echo "$out"
