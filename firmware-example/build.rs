//! Puts `memory.x` on the linker search path and adds defmt's linker script when defmt is used.
use std::{env, fs, path::PathBuf};

fn main() {
    let out = PathBuf::from(env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    fs::copy("memory.x", out.join("memory.x")).expect("memory.x is next to Cargo.toml");
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=memory.x");
    println!("cargo:rerun-if-changed=build.rs");
    if env::var_os("CARGO_FEATURE_RTT").is_some() && env::var_os("CARGO_FEATURE_QEMU").is_none() {
        println!("cargo:rustc-link-arg=-Tdefmt.x");
    }
}
