#!/usr/bin/env bash
# What each part of a noisy step costs, measured as bounds: the lane kernel alone (examples/steps,
# one thread) built as it is and with each patch of a set applied, every build timed in the same
# run, rounds interleaved. A patch replaces one part by something (nearly) free and wrong — words
# that are not random, uniforms instead of normals — so its rate is an upper bound on what any
# faster form of that part could give. None of it is for use.
#
# A set is a folder of benches/bounds/ and the commit its patches were made against, which the
# script checks out (a patch that does not apply stops it):
#   ars      (default) the ARS kernel of 40ac092 on the AVX2 path (any x86-64 CPU with AVX2)
#   17f09b1  the ChaCha8 kernel before it on the AVX-512 path (needs AVX-512)
#   724877b  the kernel of 724877b (ARS-7 on VAES, the Ziggurat on AVX-512 gathers) on the
#            AVX-512 path (needs AVX-512; measured on Zen 5)
#
#   SET=ars benches/bounds.sh [ROUNDS [PATCH ...]]   (default: 3 rounds of 5 repetitions, every
#                                                     patch of the set; about 15 min on 2 cores)
set -euo pipefail
rounds=${1:-3}
shift || true
set_name=${SET:-ars}
case "$set_name" in
    ars) base=40ac092 path=avx2 flag=avx2 ;;
    17f09b1) base=17f09b1 path=avx512 flag=avx512f ;;
    724877b) base=724877b path=avx512 flag=avx512f ;;
    *) echo "bounds.sh: no set $set_name (ars, 17f09b1, 724877b)" >&2; exit 2 ;;
esac
if ! grep -qw "$flag" /proc/cpuinfo; then
    echo "bounds.sh: this CPU has no $flag, the path set $set_name's patches change" >&2
    exit 2
fi
root=$(git rev-parse --show-toplevel)
dir="$root/benches/bounds/$set_name"
work=$(mktemp -d)
trap 'git -C "$root" worktree remove --force "$work/src" >/dev/null 2>&1 || true; rm -rf "$work"' EXIT
git -C "$root" worktree add --detach "$work/src" "$base" >/dev/null 2>&1
if [ $# -gt 0 ]; then
    variants=(as-built)
    for p in "$@"; do variants+=("$dir/$(basename "$p" .patch).patch"); done
else
    variants=(as-built "$dir"/*.patch)
fi
for v in "${variants[@]}"; do
    name=$(basename "$v" .patch)
    git -C "$work/src" checkout -q -- .
    [ "$v" = as-built ] || git -C "$work/src" apply "$v"
    # From d33a22e the example needs the `timing` feature; the sets' older commits have none.
    features=()
    grep -q '^timing = ' "$work/src/Cargo.toml" && features=(--features timing)
    (cd "$work/src" && CARGO_TARGET_DIR="$work/target" cargo build -q --release "${features[@]}" --example steps)
    cp "$work/target/release/examples/steps" "$work/steps-$name"
    echo "built $name" >&2
done
cases=(plain pose-noise slip all-three)
declare -A best
for ((r = 0; r < rounds; r++)); do
    for v in "${variants[@]}"; do
        name=$(basename "$v" .patch)
        for c in "${cases[@]}"; do
            rate=$("$work/steps-$name" "$path" 4096 1000 5 0 "$c" | sed -E 's/.*best ([0-9.]+) M.*/\1/')
            key="$name/$c"
            if [ -z "${best[$key]:-}" ] || awk "BEGIN{exit !($rate > ${best[$key]})}"; then
                best[$key]=$rate
            fi
        done
    done
done
# Plain runs the same code in every build: the share is of the as-built plain, so that the
# machine's drift in one build's plain does not move its row.
echo "| build | plain | pose noise | slip | all three | all three / as-built plain |"
echo "|---|---:|---:|---:|---:|---:|"
for v in "${variants[@]}"; do
    name=$(basename "$v" .patch)
    p=${best[as-built/plain]} a=${best[$name/all-three]}
    printf '| %s | %s | %s | %s | %s | %s %% |\n' "$name" "${best[$name/plain]}" "${best[$name/pose-noise]}" \
        "${best[$name/slip]}" "$a" "$(awk "BEGIN{printf \"%.0f\", 100 * $a / $p}")"
done
echo "(M robot-steps/s, best of $rounds rounds of 5; B = 4096, N = 1000, one thread, $path; set $set_name)"
