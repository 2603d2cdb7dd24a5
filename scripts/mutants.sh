#!/usr/bin/env bash
# Mutation testing of the hand-written core (docs/testing.md, "Mutation testing"): cargo-mutants
# over one file or module of core/src at a time, each mutant judged by the tests that matter for
# the core (its own unit tests and the cross-crate suite of tests/), one mutant at a time at low
# CPU priority. Not in CI: every mutant is an incremental rebuild of hmpc-core, hmpc and the suite
# binary (~25 s on 2 cores), so a module of 50-100 mutants takes 40-80 minutes.
#
#   scripts/mutants.sh [--timeout SECS] [--re REGEX] [--in-diff DIFF] [--iterate] [--unit]
#                      [--shard K/N] [--list] TARGET [TEST_FILTER...]
#
# TARGET   a file (core/src/nominal.rs) or a module directory (core/src/qcqp) of hmpc-core;
#          the generated robot models (core/src/models) are never mutated.
# --timeout  seconds a mutant's test run may take before it counts as a timeout (default 180;
#          the whole suite takes ~20 s unloaded, a mutant that loops forever is caught by this).
# --re     only the mutants whose name (as `--list` shows it) matches REGEX.
# --in-diff  only the mutants in code a unified diff touches (`git diff BASE -- FILE > DIFF`: the
#          code changed since an earlier run of FILE at BASE).
# --iterate  skip the mutants an earlier run into the same results directory caught or found
#          unviable, and add their outcomes to this run's (cargo-mutants --iterate; mutants are
#          matched by file, line, column and text, so only for code that has not moved since).
# --unit   judge each mutant by the core's own unit tests alone (`hmpc-core --lib`): a rebuild of
#          hmpc-core's test binary only, ~10 s instead of ~23 s. A first pass over a file whose
#          unit tests catch most mutants (qcqp/linalg.rs); then run again with --iterate and
#          without --unit, so the survivors alone meet the whole suite.
# --shard  only the K-th of N consecutive slices of the mutants (K from 0): two runs side by side
#          on one file, each in its own worktree (their results directories are per worktree).
# --list   list the mutants and stop.
# TEST_FILTER  libtest name filters for the suite (e.g. `qcqp_` `mpc_`); default every test.
#
# Results: ${CARGO_TARGET_DIR:-target}/mutants/<name>/mutants.out (cargo-mutants' caught.txt,
# missed.txt, timeout.txt, unviable.txt, outcomes.json and a log per mutant), <name> the target's
# path under core/src with '/' as '_' (qcqp_problem, nominal, mpc). The mutants are built in a
# copy of the tree with their own target directory (MUTANTS_TARGET_DIR, default
# ${CARGO_TARGET_DIR:-target}/mutants-build, kept between runs so only the workspace crates are
# rebuilt), so a run does not lock or disturb the developer's builds and leaves the tree as it was.
#
# Why these options:
# * --package hmpc-core mutates the core only; --test-package hmpc-core,hmpc-tests makes every
#   mutant's `cargo test` run in those two packages (without it cargo-mutants tests only the
#   mutated package, and the suite that tests the core lives in hmpc-tests), and
#   `-- --lib --test suite` then selects the core's unit tests and the one suite binary: no
#   doctests and no host CLI tests, which would add minutes of builds per mutant.
# * --baseline skip, and the baseline run here instead: cargo-mutants 27.1 runs its baseline in
#   the mutated packages only, ignoring --test-package (`cargo test --package=hmpc-core --lib
#   --test suite`: "no test target named `suite`"), so its own baseline always fails. The
#   unmutated tree is tested here with the same command the mutants get; a failure stops the run.
# * PROPTEST_RNG_SEED fixed (CI's, .ci/run) and no failure persistence: a mutant's verdict must
#   not depend on the cases drawn (fresh cases once made the safety layer's property tests fail
#   on the unmutated tree, see docs/testing.md), and failing cases must not be written into the
#   tree's *.proptest-regressions.
# * --profile mutants (Cargo.toml: the test profile at opt-level 1): a mutant's rebuild of hmpc-core,
#   hmpc and the suite takes ~23 s instead of ~57 s at the test profile's opt-level 2, and the suite
#   runs in the same ~18 s (measured 2026-12-22; the host crate at opt-level 0 made it 425 s).
# * --jobs 1 and --jobserver-tasks 1 under nice: the machine has two cores shared with other
#   work (cargo ignores its own -j under cargo-mutants' jobserver).
set -euo pipefail
cd "$(dirname "$0")/.."

usage() {
  sed -n '7,28p' "$0" | sed 's/^# \{0,1\}//' >&2
  exit 2
}

timeout=180
re=""
in_diff=""
iterate=0
unit=0
shard=""
list=0
while [ $# -gt 0 ]; do
  case "$1" in
    --timeout) timeout="${2:?--timeout needs seconds}"; shift 2 ;;
    --re) re="${2:?--re needs a regex}"; shift 2 ;;
    --in-diff) in_diff="${2:?--in-diff needs a diff file}"; shift 2 ;;
    --iterate) iterate=1; shift ;;
    --unit) unit=1; shift ;;
    --shard) shard="${2:?--shard needs K/N}"; shift 2 ;;
    --list) list=1; shift ;;
    -h | --help) usage ;;
    -*) echo "mutants.sh: unknown option $1" >&2; usage ;;
    *) break ;;
  esac
done
[ $# -ge 1 ] || usage
target="${1%/}"
shift
case "$target" in
  core/src/models | core/src/models/*)
    echo "mutants.sh: $target is generated (models-gen); mutate the generator instead" >&2
    exit 2 ;;
  core/src/*.rs | core/src/*/*.rs)
    [ -f "$target" ] || { echo "mutants.sh: no file $target" >&2; exit 2; }
    files=(--file "$target") ;;
  core/src/*)
    [ -d "$target" ] || { echo "mutants.sh: no module directory $target" >&2; exit 2; }
    # The module's directory and its root file beside it (core/src/linearise.rs) if it has one.
    files=(--file "$target/**/*.rs")
    [ -f "$target.rs" ] && files+=(--file "$target.rs") ;;
  *)
    echo "mutants.sh: TARGET must be a file or directory under core/src, not $target" >&2
    exit 2 ;;
esac
command -v cargo-mutants > /dev/null || [ -x "$HOME/.cargo/bin/cargo-mutants" ] || {
  echo "mutants.sh: cargo-mutants not found (cargo install --locked cargo-mutants)" >&2
  exit 2
}

name="${target#core/src/}"
name="${name%.rs}"
name="${name//\//_}"
base="${CARGO_TARGET_DIR:-$PWD/target}"
out="$base/mutants/$name"
mutants_target="${MUTANTS_TARGET_DIR:-$base/mutants-build}"

args=(mutants --package hmpc-core "${files[@]}" --exclude 'core/src/models/**')
[ -n "$re" ] && args+=(--re "$re")
if [ -n "$in_diff" ]; then
  [ -f "$in_diff" ] || { echo "mutants.sh: no diff file $in_diff" >&2; exit 2; }
  args+=(--in-diff "$(realpath "$in_diff")")
fi
[ "$iterate" = 1 ] && args+=(--iterate)
[ -n "$shard" ] && args+=(--shard "$shard")
if [ "$list" = 1 ]; then
  CARGO_TARGET_DIR="$mutants_target" exec nice -n 19 cargo "${args[@]}" --list
fi
export PROPTEST_RNG_SEED="${PROPTEST_RNG_SEED:-20261212}" PROPTEST_DISABLE_FAILURE_PERSISTENCE=1
tests=(--lib --test suite)
test_packages=(hmpc-core hmpc-tests)
if [ "$unit" = 1 ]; then
  tests=(--lib)
  test_packages=(hmpc-core)
fi
[ $# -gt 0 ] && tests+=(-- "$@")
package_args=()
for p in "${test_packages[@]}"; do package_args+=(-p "$p"); done
package_list="${test_packages[*]}"
args+=(--profile mutants --test-package "${package_list// /,}" --baseline skip --timeout "$timeout" --build-timeout 1200 --jobs 1
  --jobserver-tasks 1 --output "$out" --no-shuffle -- "${tests[@]}")

mkdir -p "$out"
# The baseline in the developer's target directory, where the unmutated tree is usually built.
echo "mutants.sh: baseline: cargo test ${package_args[*]} ${tests[*]}"
CARGO_TARGET_DIR="$base" nice -n 19 cargo test -j 1 -q --profile mutants "${package_args[@]}" "${tests[@]}" > "$out/baseline.log" 2>&1 || {
  echo "mutants.sh: the tests fail on the unmutated tree; see $out/baseline.log" >&2
  exit 4
}
echo "mutants.sh: $target -> $out/mutants.out (mutant builds in $mutants_target)"
status=0
CARGO_TARGET_DIR="$mutants_target" nice -n 19 cargo "${args[@]}" || status=$?
# cargo-mutants exits 0 when every mutant was caught, 2 when some were missed, 3 on timeouts;
# anything else is an error of the run itself.
case "$status" in
  0 | 2 | 3) ;;
  *) exit "$status" ;;
esac

mo="$out/mutants.out"
count() { if [ -f "$mo/$1" ]; then wc -l < "$mo/$1" | tr -d ' '; else echo 0; fi; }
# With --iterate the earlier runs' catches are in previously_caught.txt.
caught=$(( $(count caught.txt) + $(count previously_caught.txt) ))
missed=$(count missed.txt)
timeouts=$(count timeout.txt)
unviable=$(count unviable.txt)
total=$((caught + missed + timeouts + unviable))
viable=$((caught + missed + timeouts))
echo
echo "$target: $total mutants, $caught caught, $missed missed, $timeouts timeouts, $unviable unviable"
if [ "$viable" -gt 0 ]; then
  # A timeout is counted as caught (the mutant made the tests hang), as cargo-mutants does.
  echo "caught (with timeouts) $(( (caught + timeouts) * 100 / viable )) % of $viable viable"
fi
if [ "$missed" -gt 0 ]; then
  echo "missed:"
  sed 's/^/  /' "$mo/missed.txt"
fi
exit "$status"
