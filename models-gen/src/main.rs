//! `hmpc-models-gen SIDE.toml OUT.rs [CORE_PATH]`: writes the generated model module.
//!
//! `CORE_PATH` is how the generated code names `hmpc-core`: `crate` (default, for modules
//! inside the core) or `hmpc_core` (for modules in other crates).
use std::path::Path;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (side, out, core) = match args.as_slice() {
        [side, out] => (side, out, "crate"),
        [side, out, core] => (side, out, core.as_str()),
        _ => {
            eprintln!("usage: hmpc-models-gen SIDE.toml OUT.rs [CORE_PATH]");
            return ExitCode::from(2);
        }
    };
    match hmpc_models_gen::generate_file(Path::new(side), side, core) {
        Ok(text) => match std::fs::write(out, text) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("error: {out}: cannot write: {e}");
                ExitCode::FAILURE
            }
        },
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
