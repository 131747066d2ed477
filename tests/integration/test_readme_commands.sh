#!/usr/bin/env bash
# Issue 31: the documentation's commands run as written. Every command block of README.md (and
# each docs/*.md block marked runnable) runs in a scratch folder against the built binaries, on
# loopback, by tests/integration/readme_commands.py, which says how the markers work.
set -euo pipefail
SL=$(realpath "${1:?usage: test_readme_commands.sh SIGHTLINE_BINARY ROOT}")
ROOT=$(realpath "${2:?usage: test_readme_commands.sh SIGHTLINE_BINARY ROOT}")
# The documented paths are the release build's: another build's tests skip this one.
if [ "$SL" != "$ROOT/build/release/clients/cli/sightline" ]; then
  echo "SKIP: the documentation runs build/release's binaries, this is $SL"
  exit 77
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
python3 "$ROOT/tests/integration/readme_commands.py" "$ROOT" "$tmp"
