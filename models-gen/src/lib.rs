//! hmpc-models-gen: reads a URDF and its loop-closure side file, writes no_std Rust dynamics.
