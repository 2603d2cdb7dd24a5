//! Subcommands of the `hmpc` binary, one module each.
