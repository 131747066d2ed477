#!/usr/bin/env bash
# Runs the libFuzzer targets of a fuzz build (docs/fuzzing.md).
#   fuzz/run.sh smoke BUILD [SECONDS]   replay each target's seed corpus, then fuzz SECONDS (10)
#   fuzz/run.sh long  BUILD [SECONDS]   the same, SECONDS (600) each, keeping what it finds
#   fuzz/run.sh corpus BUILD            rewrite the seed corpus with BUILD/fuzz/make_corpus
# SIGHTLINE_FUZZ_TARGETS="fuzz_png16 ..." limits the targets. Any crash, leak, timeout or
# out-of-memory fails the run; the input that caused it is saved under BUILD/fuzz/artifacts/.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
mode=${1:?usage: fuzz/run.sh smoke|long|corpus BUILD [SECONDS]}
build=$(cd "${2:?the fuzz build folder, e.g. build/fuzz}" && pwd)
corpus="$ROOT/fuzz/corpus"

if [ "$mode" = corpus ]; then
  exec "$build/fuzz/make_corpus" "$corpus"
fi
case "$mode" in
  smoke) seconds=${3:-10} ;;
  long) seconds=${3:-600} ;;
  *) echo "fuzz/run.sh: unknown mode '$mode'" >&2; exit 2 ;;
esac

targets=${SIGHTLINE_FUZZ_TARGETS:-$(cd "$ROOT/fuzz" && ls fuzz_*.cpp | sed 's/\.cpp$//')}
artifacts="$build/fuzz/artifacts"
mkdir -p "$artifacts"
failed=()
for t in $targets; do
  bin="$build/fuzz/$t"
  [ -x "$bin" ] || { echo "fuzz/run.sh: $bin is not built" >&2; exit 1; }
  # New inputs go to a folder in the build (first); the checked-in seeds (second) are only read.
  work="$build/fuzz/corpus-new/$t"
  [ "$mode" = smoke ] && rm -rf "$work"
  mkdir -p "$work"
  log="$build/fuzz/$t.log"
  start=$(date +%s)
  rc=0
  # -timeout: one input may take this long under ASan on a loaded 2-core machine.
  "$bin" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
    -artifact_prefix="$artifacts/$t-" "$work" "$corpus/$t" >"$log" 2>&1 || rc=$?
  elapsed=$(($(date +%s) - start))
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -n 1)
  seeds=$(find "$corpus/$t" -type f | wc -l)
  if [ "$rc" -ne 0 ]; then
    failed+=("$t")
    echo "fuzz: $t FAILED (exit $rc) after ${elapsed}s; log $log:" >&2
    grep -E "ERROR|FUZZ_CHECK|SUMMARY|Test unit written|runtime error" "$log" | head -n 20 >&2 || true
  else
    echo "fuzz: $t ok: ${runs:-?} inputs in ${elapsed}s ($seeds seeds replayed), 0 crashes"
  fi
done
if ((${#failed[@]})); then
  echo "fuzz: ${#failed[@]} target(s) failed: ${failed[*]}" >&2
  exit 1
fi
