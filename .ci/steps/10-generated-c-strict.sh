#!/usr/bin/env bash
# The committed generated C compiles with no warning under gcc and clang in strict C99 mode.
set -euo pipefail
cd "$(dirname "$0")/../.."
read -ra strict < cli/strict-c-flags.txt   # the one list of strict flags
flags=(-O2 "${strict[@]}" -c)
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
for cc in gcc clang; do
  command -v "$cc" >/dev/null || { echo "$cc missing"; exit 1; }
  for f in generated/c/*.c; do
    "$cc" "${flags[@]}" "$f" -o "$tmp/$(basename "$f" .c).o"
  done
  echo "$cc: $(ls generated/c/*.c | wc -l) files compiled warning-free"
done
