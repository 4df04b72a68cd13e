#!/usr/bin/env bash
# Run one fuzz target for SECONDS (default 600) and append its summary to fuzz/log.txt:
#   fuzz/run.sh vox 600
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
target="$1"
seconds="${2:-600}"
cd "$here"
mkdir -p "corpus/$target" logs
start=$(date -u +%FT%TZ)
# 2 GiB of memory and 4 s an input: a lying size field that allocates, or a loop, is a crash.
status=0
cargo +nightly fuzz run -O "$target" "corpus/$target" -- \
    -max_total_time="$seconds" -rss_limit_mb=2048 -malloc_limit_mb=1024 -timeout=4 \
    -print_final_stats=1 >"logs/$target.txt" 2>&1 || status=$?
runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "logs/$target.txt" | grep -o '[0-9]*$' || echo '?')
echo "$start $target ${seconds}s runs=$runs status=$status corpus=$(ls "corpus/$target" | wc -l)" >> log.txt
