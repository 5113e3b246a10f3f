#!/usr/bin/env bash
# Move every file of SRC_DIR into DST_DIR (same relative path) unless DST
# already holds the same bytes; then remove SRC_DIR. Unchanged generated
# files keep their time stamps, so make rebuilds only what includes a
# header whose content changed. Usage: move-if-changed.sh SRC_DIR DST_DIR
set -eu
src=$1 dst=$2
(cd "$src" && find . -type f) | while read -r f; do
  if ! cmp -s "$src/$f" "$dst/$f"; then
    mkdir -p "$(dirname "$dst/$f")"
    mv -f "$src/$f" "$dst/$f"
  fi
done
rm -rf "$src"
