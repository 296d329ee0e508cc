#!/usr/bin/env bash
# Regenerates the OctoMap conformance fixtures in tests/fixtures/octomap/.
#
# 1. `cargo run --example octomap_scans` renders the scans (7 x 7 m room frames and hand-made
#    edge cases) and writes, per case, scans.txt and our own trees built from it
#    (ours.ot, ours.bt, ours_color.ot).
# 2. The reference tool, linked against OctoMap 1.9.7 (Debian liboctomap-dev), builds the same
#    scans with OcTree::insertPointCloud and writes reference.{ot,bt}, reference_color.ot and
#    leaf dumps; it also dumps our files as OctoMap reads them (ours_*_octomap.txt).
# tests/octomap_conformance.rs compares the two without needing OctoMap.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
cd "$root"
bin="$(bash scripts/octomap/build.sh | tail -n 1)"
fix=tests/fixtures/octomap
cargo run --quiet --example octomap_scans -- "$fix"
for case in room edge; do
  d="$fix/$case"
  "$bin" build "$d/scans.txt" "$d"
  "$bin" dump "$d/ours.ot" "$d/ours_ot_octomap.txt"
  "$bin" dump "$d/ours.bt" "$d/ours_bt_octomap.txt"
  "$bin" dump "$d/ours_color.ot" "$d/ours_color_octomap.txt"
done
# The room's leaf dumps and our own files are large; its .ot/.bt bytes carry the same
# information (the test compares them byte for byte), so only the edge case keeps dumps.
rm -f "$fix"/room/*.txt.tmp "$fix"/room/reference_leaves.txt "$fix"/room/reference_ml_leaves.txt \
  "$fix"/room/reference_color_leaves.txt "$fix"/room/ours*
# Our .ot/.bt are byte-identical to the reference (tested), so only the colour dump stays.
rm -f "$fix"/edge/ours.ot "$fix"/edge/ours.bt "$fix"/edge/ours_color.ot \
  "$fix"/edge/ours_ot_octomap.txt "$fix"/edge/ours_bt_octomap.txt
du -sh "$fix"/*
