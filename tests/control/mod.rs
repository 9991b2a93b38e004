//! The generated controllers: generated Rust, generated C (over FFI) and the reference
//! implementation of the same laws agree; the closed loop has the designed eigenvalues; the
//! observer converges at the rate the theory predicts; every design check rejects a bad spec with
//! a clear message. Numbers are printed (`cargo test -p armgen-tests --test all control:: -- --nocapture`).

use armgen::control::common::complex_eigs;
use armgen::control::design::Design;
use armgen::control::Kind;
use armgen_runtime::compare::{max_abs_of, max_of, min_of, nan_max};
use armgen_tests::control::{committed, reference as reference_impl, Impl, Inputs, Plain};
use armgen_tests::*;
use nalgebra::{Complex, DMatrix, DVector};
use rand::{Rng, SeedableRng};

/// Right-hand side of the plant ODE: (t, q, q̇) → q̈.
type PlantRhs<'a> = dyn Fn(f64, &DVector<f64>, &DVector<f64>) -> DVector<f64> + 'a;

fn entry(name: &str) -> Entry {
    bundled().into_iter().find(|e| e.name == name).expect("bundled robot")
}

/// The controller spec a bundled robot's controllers were generated from.
fn spec_path(name: &str) -> std::path::PathBuf {
    root().join(format!("urdf/{name}.control.toml"))
}

fn design_for(e: &Entry, spec_text: Option<&str>) -> armgen::Result<Design> {
    let mut gen = armgen::Config::from_description(description(e));
    gen.langs(&[armgen::Lang::C, armgen::Lang::Rust]);
    // The scratch folder must outlive `controller_design`, which reads the spec.
    let dir = tempdir();
    match spec_text {
        None => gen.controller(spec_path(&e.name)),
        Some(t) => {
            let p = dir.join("spec.control.toml");
            std::fs::write(&p, t).unwrap();
            gen.controller(&p)
        }
    };
    Ok(gen.controller_design()?.expect("a controller was configured"))
}

fn tempdir() -> Scratch {
    scratch("control-test")
}

fn kind(id: &str) -> Kind {
    Kind::of(id).unwrap()
}

fn rel(a: &[f64], b: &[f64]) -> f64 {
    rel_err(a, b, 1e-9)
}

mod agreement;
mod eigenvalues;
mod hardening;
mod margins;
mod observer;
mod runtime_params;
mod seed;
mod spec_errors;

#[allow(unused_imports)]
use {agreement::*, eigenvalues::*, hardening::*, observer::*, seed::*, spec_errors::*};
