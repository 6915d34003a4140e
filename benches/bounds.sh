#!/usr/bin/env bash
# What each part of a noisy step costs, measured as bounds: the lane kernel alone (examples/steps,
# one thread, AVX-512) built as it is and with each patch of benches/bounds/ applied, every build
# timed in the same run, rounds interleaved. A patch replaces one part by something (nearly) free
# and wrong — words that are not random, uniforms instead of normals — so its rate is an upper
# bound on what any faster form of that part could give. None of it is for use.
# The patches are against the kernel of commit 17f09b1 (ChaCha8 words, AVX-512), which the script
# checks out: they measure that kernel, the one whose table is in benches/README.md. The kernel
# has since moved to ARS words (rust/src/kernel/ars.rs); to bound it, make the patches again
# against it and set BASE=HEAD. An AVX-512 CPU is needed (the patches change that path).
#
#   benches/bounds.sh [ROUNDS [PATCH ...]]   (default: 3 rounds of 5 repetitions, every patch;
#                                             about 20 min on 2 cores)
set -euo pipefail
rounds=${1:-3}
shift || true
root=$(git rev-parse --show-toplevel)
work=$(mktemp -d)
trap 'git -C "$root" worktree remove --force "$work/src" >/dev/null 2>&1 || true; rm -rf "$work"' EXIT
if ! grep -qw avx512f /proc/cpuinfo; then
    echo "bounds.sh: this CPU has no AVX-512, the path the patches change" >&2
    exit 2
fi
git -C "$root" worktree add --detach "$work/src" "${BASE:-17f09b1}" >/dev/null 2>&1
if [ $# -gt 0 ]; then
    variants=(as-built)
    for p in "$@"; do variants+=("$root/benches/bounds/$(basename "$p" .patch).patch"); done
else
    variants=(as-built "$root"/benches/bounds/*.patch)
fi
for v in "${variants[@]}"; do
    name=$(basename "$v" .patch)
    git -C "$work/src" checkout -q -- .
    [ "$v" = as-built ] || git -C "$work/src" apply "$v"
    (cd "$work/src" && CARGO_TARGET_DIR="$work/target" cargo build -q --release --example steps)
    cp "$work/target/release/examples/steps" "$work/steps-$name"
    echo "built $name" >&2
done
cases=(plain pose-noise slip all-three)
declare -A best
for ((r = 0; r < rounds; r++)); do
    for v in "${variants[@]}"; do
        name=$(basename "$v" .patch)
        for c in "${cases[@]}"; do
            rate=$("$work/steps-$name" avx512 4096 1000 5 0 "$c" | sed -E 's/.*best ([0-9.]+) M.*/\1/')
            key="$name/$c"
            if [ -z "${best[$key]:-}" ] || awk "BEGIN{exit !($rate > ${best[$key]})}"; then
                best[$key]=$rate
            fi
        done
    done
done
echo "| build | plain | pose noise | slip | all three | all three / plain |"
echo "|---|---:|---:|---:|---:|---:|"
for v in "${variants[@]}"; do
    name=$(basename "$v" .patch)
    p=${best[$name/plain]} a=${best[$name/all-three]}
    printf '| %s | %s | %s | %s | %s | %s %% |\n' "$name" "$p" "${best[$name/pose-noise]}" \
        "${best[$name/slip]}" "$a" "$(awk "BEGIN{printf \"%.0f\", 100 * $a / $p}")"
done
echo "(M robot-steps/s, best of $rounds rounds of 5; B = 4096, N = 1000, one thread, AVX-512)"
