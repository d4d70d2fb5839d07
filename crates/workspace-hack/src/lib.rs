//! No code. This crate's manifest asks for the union of the features the workspace's
//! builds enable on a few shared dependencies, so that `cargo test` and maturin's build of
//! the Python extension compile each of them once (see its Cargo.toml).
