//! The workspace-level tests (`armgen-tests`), one test binary: each file of this folder is a
//! module (one link of the generated code, the library and their dependencies instead of one
//! per file). One file's tests: `cargo test --release -p armgen-tests --test all MODULE::`
//! (e.g. `control::`, or `mcu:: -- --ignored` for the emulated Cortex-M4F).

mod f32_bound;

mod closed_forms;
mod control;
mod drift;
mod f32;
mod fast_math;
mod generated_vs_reference;
mod mcu;
mod mujoco;
mod pinocchio;
mod regressor;
mod regressor_rank;
mod split;
mod task_space;
