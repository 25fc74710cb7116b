#!/bin/sh
# Runs each fuzz target for a fixed time budget (seconds, default 300 each) and keeps any
# crash or hang under fuzz/artifacts/<target>/ (turn each into a regression test in
# crates/eccentric-sim/tests/fuzz_inputs.rs). Needs cargo-fuzz (`cargo install
# cargo-fuzz --locked`); runs on the stable toolchain with `-s none` (no sanitizer: the
# crates forbid unsafe code, so AddressSanitizer would find nothing the panics and the
# time and memory limits do not), coverage-guided all the same.
#   fuzz/run.sh [SECONDS]
set -eu
budget="${1:-300}"
cd "$(dirname "$0")"
command -v cargo-fuzz >/dev/null 2>&1 || { echo "cargo-fuzz is not installed: cargo install cargo-fuzz" >&2; exit 2; }
status=0
for target in scenario identify_csv; do
    mkdir -p "corpus/$target"
    echo "== $target: $budget s"
    # -timeout: an input that takes longer than 10 s is reported as a hang.
    cargo fuzz run -s none -O "$target" "corpus/$target" "seeds/$target" -- \
        -max_total_time="$budget" -timeout=10 -rss_limit_mb=2048 -max_len=65536 || status=1
done
exit $status
