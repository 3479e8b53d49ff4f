#!/bin/bash
# Time a make target as a newcomer waits for it: a fresh clone of this checkout's HEAD (no .venv),
# Taichi's offline cache and pip's cache moved aside for the run (and PIP_NO_CACHE_DIR=1) and put back afterwards.
# Usage: scripts/time_fresh_clone.sh [TARGET] [DIR]   (default: test, /tmp/nnsample-fresh)
set -u
target=${1:-test}
dir=${2:-/tmp/nnsample-fresh}
repo=$(git -C "$(dirname "$0")/.." rev-parse --show-toplevel)
rm -rf "$dir" && git clone -q "$repo" "$dir" && cd "$dir" || exit 1
echo "make $target in a fresh clone of $(git rev-parse --short HEAD), $(date -u +%FT%TZ)"
for c in taichi pip; do [ -e ~/.cache/$c ] && mv ~/.cache/$c ~/.cache/$c.aside-fresh; done
export PIP_NO_CACHE_DIR=1  # pip writes no new cache either
t0=$(date +%s)
make "$target" > "$dir.log" 2>&1
rc=$?
echo "make $target: rc $rc in $(( $(date +%s) - t0 )) s (log: $dir.log)"
for c in taichi pip; do
  [ -e ~/.cache/$c.aside-fresh ] && { rm -rf ~/.cache/$c; mv ~/.cache/$c.aside-fresh ~/.cache/$c; }
done
exit $rc
