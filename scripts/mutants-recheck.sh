#!/usr/bin/env bash
# Re-checks the mutants a run of scripts/mutants.sh missed against the tree as it is now (after
# tests were added for them): applies each missed mutant's diff from the run's output, runs the
# given tests, reverts. Prints `killed` or `SURVIVED` per mutant, and `NOPATCH` where the diff no
# longer applies (the code moved; check that one by hand). Much faster than a new run: only the
# missed mutants, only the tests named.
#
#   scripts/mutants-recheck.sh MUTANTS_OUT [CARGO_TEST_ARGS...]
#
# MUTANTS_OUT     a run's output directory, e.g. target/mutants/qcqp_fixed/mutants.out
# CARGO_TEST_ARGS what to run per mutant (default: -p hmpc-core --lib); for example
#                 `-p hmpc-core --lib fixed` (the unit tests whose name contains "fixed") or
#                 `-p hmpc-core -p hmpc-tests --lib --test suite` (what mutants.sh runs).
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:?usage: scripts/mutants-recheck.sh MUTANTS_OUT [CARGO_TEST_ARGS...]}"
shift
[ -f "$out/outcomes.json" ] || { echo "mutants-recheck.sh: no $out/outcomes.json" >&2; exit 2; }
args=("$@")
[ ${#args[@]} -gt 0 ] || args=(-p hmpc-core --lib)
export PROPTEST_RNG_SEED="${PROPTEST_RNG_SEED:-20261212}" PROPTEST_DISABLE_FAILURE_PERSISTENCE=1
mapfile -t missed < <(python3 - "$out/outcomes.json" <<'P'
import json, sys
for o in json.load(open(sys.argv[1]))["outcomes"]:
    if o["summary"] == "MissedMutant":
        print(o["diff_path"] + "\t" + o["scenario"]["Mutant"]["name"])
P
)
# A mutant applied when the script stops (Ctrl-C, an error) is reverted on the way out.
applied=""
trap '[ -z "$applied" ] || patch -s -R --no-backup-if-mismatch "$target" < "$applied"' EXIT
for entry in ${missed[@]+"${missed[@]}"}; do
  diff="${entry%%$'\t'*}"
  name="${entry#*$'\t'}"
  target=$(head -1 "$out/$diff" | sed 's/^--- //')
  if ! patch -s --dry-run "$target" < "$out/$diff" > /dev/null 2>&1; then
    echo "NOPATCH  $name"
    continue
  fi
  patch -s --no-backup-if-mismatch "$target" < "$out/$diff"
  applied="$out/$diff"
  if timeout 600 cargo test -q "${args[@]}" > /dev/null 2>&1; then verdict=SURVIVED; else verdict=killed; fi
  patch -s -R --no-backup-if-mismatch "$target" < "$out/$diff"
  applied=""
  echo "$verdict $name"
done
