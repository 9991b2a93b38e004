//! The integration tests of the `armgen` library, one test binary: each file of this folder is
//! a module (one link of the library and its dependencies instead of one per file). One file's
//! tests: `cargo test --release -p armgen --test codegen MODULE::` (e.g. `mjcf::`).

mod as_written;
mod base_rank;
mod build_script;
mod dims;
mod front;
mod function_groups;
mod fuzz_regressions;
mod mjcf;
mod random_urdf;
