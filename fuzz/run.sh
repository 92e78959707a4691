#!/usr/bin/env bash
# Runs one fuzz target with the project's limits (nightly, outside CI):
#   fuzz/run.sh obj|gltf|scene|image|sequence|resume|layers [SECONDS]   (default 600)
# New inputs go to fuzz/corpus/TARGET (not committed); crashes to fuzz/artifacts/TARGET.
# A crash is a panic, an abort, more than 2 GB of memory, or one input running past 20 s; the run
# goes on after one (fork mode) so a single pass collects them all. `-O` builds as `cargo build
# --release` does (no debug assertions), so a crash here is a crash of the shipped binary.
set -euo pipefail
cd "$(dirname "$0")"
target=${1:?usage: fuzz/run.sh obj|gltf|scene|image|sequence|resume|layers [SECONDS]}
seconds=${2:-600}
case "$target" in
  sequence | scene) max_len=16384 ;;
  obj | gltf | image | resume | layers) max_len=65536 ;;
  *) echo "unknown target $target: obj, gltf, scene, image, sequence, resume or layers" >&2; exit 2 ;;
esac
[ -d "seeds/$target" ] || ./make-seeds.sh
mkdir -p "corpus/$target"
exec cargo +nightly fuzz run -O "$target" "corpus/$target" "seeds/$target" -- \
  -rss_limit_mb=2048 -malloc_limit_mb=2048 -max_len="$max_len" -timeout=20 \
  -max_total_time="$seconds" -fork=1 -ignore_crashes=1 -ignore_ooms=1 -ignore_timeouts=1 \
  -dict="dicts/$target.dict" -print_final_stats=1
