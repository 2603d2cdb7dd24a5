#!/usr/bin/env bash
# Regenerates every committed generated model file from models/**. Deterministic; needs only
# cargo (and rustfmt, which ships with it). CI runs this and fails on `git diff`.
set -euo pipefail
cd "$(dirname "$0")/.."

gen() {
  cargo run --quiet -p hmpc-models-gen -- "$@"
  rustfmt --edition 2021 "$2"
}

gen models/scorpio/scorpio.toml core/src/models/scorpio.rs
gen models/scorpio/scorpio-reduced.toml core/src/models/scorpio_reduced.rs
gen models/panda/panda.toml core/src/models/panda.rs
# Test-only fixture (closed-form check), compiled into the hmpc-tests helper library.
gen models/test/planar-arm.toml tests/src/planar_arm.rs hmpc_core
