//! The integration tests of `armgen-cli`, one test binary: each file of this folder is a module
//! (one link of the library and its dependencies instead of one per file). One file's tests:
//! `cargo test --release -p armgen-cli --test cli MODULE::` (e.g. `identify::`).
//! `check_c_tempdir.rs` stays a binary of its own: it points TMPDIR at a fresh folder for the
//! whole process.

mod check_c;
mod control_cli;
mod doc_links;
mod errors;
mod hardening;
mod hostile_cli;
mod huge_numbers;
mod identify;
mod identities;
mod injection;
mod layers;
mod lint;
mod mjcf_errors;
mod names;
mod nan_paths;
mod op_targets;
mod payload;
mod simulate;
mod stats_cli;
