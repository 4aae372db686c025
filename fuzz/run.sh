#!/usr/bin/env bash
# Builds the fuzz targets and runs each for a fixed budget on the committed seed corpus.
#
#   fuzz/run.sh [SECONDS_PER_TARGET] [TARGET...]     (default: 60 s, every target)
#
# Route (stable toolchain, no nightly, no cargo-fuzz needed): libFuzzer through the
# `libfuzzer-sys` crate, with the same coverage instrumentation cargo-fuzz asks rustc for
# (`-C passes=sancov-module` and the sanitizer-coverage LLVM options are stable codegen
# flags). No AddressSanitizer: it needs the unstable `-Z sanitizer` (our code is safe Rust;
# `RUSTC_BOOTSTRAP=1 cargo fuzz run TARGET` with cargo-fuzz installed is the route for it).
# Debug assertions and overflow checks are on, so an arithmetic overflow is a crash.
#
# New corpus entries go to fuzz/target/corpus/<target>/ (not committed); a crash is saved
# in fuzz/artifacts/<target>/ and the script exits 1. Needs a C++ compiler (g++ or clang++)
# for libFuzzer itself.
set -euo pipefail
cd "$(dirname "$0")"

budget="${1:-60}"
shift || true
all_targets=$(sed -n 's/^name = "\([a-z_0-9]*\)"$/\1/p' Cargo.toml | grep -v -e '^wavegate-fuzz$')
targets="${*:-$all_targets}"

export RUSTFLAGS="${RUSTFLAGS:-} -C passes=sancov-module \
 -C llvm-args=-sanitizer-coverage-level=4 \
 -C llvm-args=-sanitizer-coverage-inline-8bit-counters \
 -C llvm-args=-sanitizer-coverage-pc-table \
 -C llvm-args=-sanitizer-coverage-trace-compares \
 --cfg fuzzing"
# An explicit --target keeps RUSTFLAGS off build scripts and proc macros (as cargo-fuzz
# does): those are linked without libFuzzer and cannot take the instrumentation.
triple=$(rustc -vV | sed -n 's/^host: //p')
# shellcheck disable=SC2086
cargo build --locked --target "$triple" $(printf -- '--bin %s ' $targets)

status=0
for t in $targets; do
  mkdir -p "target/corpus/$t" "artifacts/$t" "corpus/$t"
  echo "== fuzz $t for ${budget}s"
  log="target/fuzz-$t.log"
  if ! "target/$triple/debug/$t" "target/corpus/$t" "corpus/$t" \
      -max_total_time="$budget" -timeout=20 -rss_limit_mb=3072 -max_len=1048576 \
      -artifact_prefix="artifacts/$t/" -print_final_stats=1 >"$log" 2>&1; then
    status=1
    echo "!! $t: crash or failure, see fuzz/$log and fuzz/artifacts/$t/"
    tail -40 "$log"
  fi
  grep -E '^stat::number_of_executed_units|^stat::peak_rss_mb|^#[0-9]+.*DONE' "$log" || true
  echo "== $t: $(find "target/corpus/$t" -type f | wc -l) inputs in the working corpus fuzz/target/corpus/$t"
done
exit $status
