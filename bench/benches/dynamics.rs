//! Every generated function of every bundled robot: generated Rust vs generated C (FFI, `-O3
//! -march=x86-64-v3`) vs the numeric reference (`armgen_runtime::reference`, nalgebra), on the
//! same 64 states in the same run; and the full HOFA controller step (Rust vs C vs the reference
//! controller) for robots whose controller is generated.
//!
//! `cargo bench -p armgen-bench` runs it (criterion; filter with e.g. `-- sagittarius/`), then
//! `cargo run --release -p armgen-bench --bin summary` prints the ratios. Each iteration calls
//! the function once on the next state (cycling), so the time is per call; the reference returns
//! freshly allocated nalgebra vectors, which is part of its cost.

use armgen_bench::{reference, states, Visitor, STATES};
use armgen_runtime::control::Controller;
use armgen_runtime::reference::control::Controller as RefController;
use armgen_runtime::Dynamics;
use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::DVector;
use std::hint::black_box;
use std::time::Duration;

struct Bench<'a>(&'a mut Criterion);

/// `b.iter` over the states, one call per iteration.
macro_rules! cycle {
    ($group:expr, $id:expr, $states:expr, |$s:ident| $body:expr) => {{
        let states = $states;
        $group.bench_function($id, |b| {
            let mut i = 0usize;
            b.iter(|| {
                let $s = &states[i % STATES];
                i = i.wrapping_add(1);
                black_box($body)
            })
        });
    }};
}

impl Visitor for Bench<'_> {
    fn robot<R: Dynamics<N>, C: Dynamics<N>, const N: usize>(&mut self, name: &str) {
        let model = reference(name);
        let st = states::<N>(&model);
        let st = &st;
        let model = &model;
        {
            let mut g = self.0.benchmark_group(format!("{name}/mass_matrix"));
            cycle!(g, "rust", st, |s| {
                let mut m = [[0.0; N]; N];
                R::mass_matrix(black_box(&s.q), &mut m);
                m
            });
            cycle!(g, "c", st, |s| {
                let mut m = [[0.0; N]; N];
                C::mass_matrix(black_box(&s.q), &mut m);
                m
            });
            cycle!(g, "reference", st, |s| model.mass_matrix(black_box(&s.vq)));
            g.finish();
        }
        {
            let mut g = self.0.benchmark_group(format!("{name}/coriolis_matrix"));
            cycle!(g, "rust", st, |s| {
                let mut m = [[0.0; N]; N];
                R::coriolis_matrix(black_box(&s.q), black_box(&s.qd), &mut m);
                m
            });
            cycle!(g, "c", st, |s| {
                let mut m = [[0.0; N]; N];
                C::coriolis_matrix(black_box(&s.q), black_box(&s.qd), &mut m);
                m
            });
            cycle!(g, "reference", st, |s| model.coriolis_matrix(black_box(&s.vq), black_box(&s.vqd)));
            g.finish();
        }
        {
            let mut g = self.0.benchmark_group(format!("{name}/gravity"));
            cycle!(g, "rust", st, |s| {
                let mut x = [0.0; N];
                R::gravity(black_box(&s.q), &mut x);
                x
            });
            cycle!(g, "c", st, |s| {
                let mut x = [0.0; N];
                C::gravity(black_box(&s.q), &mut x);
                x
            });
            cycle!(g, "reference", st, |s| model.gravity_torque(black_box(&s.vq)));
            g.finish();
        }
        {
            let mut g = self.0.benchmark_group(format!("{name}/inverse_dynamics"));
            cycle!(g, "rust", st, |s| {
                let mut x = [0.0; N];
                R::inverse_dynamics(black_box(&s.q), black_box(&s.qd), black_box(&s.qdd), &mut x);
                x
            });
            cycle!(g, "c", st, |s| {
                let mut x = [0.0; N];
                C::inverse_dynamics(black_box(&s.q), black_box(&s.qd), black_box(&s.qdd), &mut x);
                x
            });
            cycle!(g, "reference", st, |s| model.inverse_dynamics(
                black_box(&s.vq),
                black_box(&s.vqd),
                black_box(&s.vqdd)
            ));
            g.finish();
        }
        {
            let mut g = self.0.benchmark_group(format!("{name}/forward_dynamics"));
            cycle!(g, "rust", st, |s| {
                let mut x = [0.0; N];
                R::forward_dynamics(black_box(&s.q), black_box(&s.qd), black_box(&s.tau), &mut x);
                x
            });
            cycle!(g, "c", st, |s| {
                let mut x = [0.0; N];
                C::forward_dynamics(black_box(&s.q), black_box(&s.qd), black_box(&s.tau), &mut x);
                x
            });
            cycle!(g, "reference", st, |s| model.forward_dynamics(
                black_box(&s.vq),
                black_box(&s.vqd),
                black_box(&s.vtau)
            ));
            g.finish();
        }
    }

    fn controller<R: Controller<N>, C: Controller<N>, const N: usize>(&mut self, name: &str) {
        let model = reference(name);
        let st = states::<N>(&model);
        // Track a slow reference; the measurement is the state plus a small error.
        let refs: Vec<[[f64; N]; 3]> =
            st.iter().map(|s| [std::array::from_fn(|i| s.q[i] + 1e-2 * s.qdd[i]), s.qd, s.qdd]).collect();
        let mut g = self.0.benchmark_group(format!("{name}/hofa_step"));
        g.bench_function("rust", |b| {
            let mut state = R::init();
            let mut i = 0usize;
            b.iter(|| {
                let (s, r) = (&st[i % STATES], &refs[i % STATES]);
                i = i.wrapping_add(1);
                let mut tau = [0.0; N];
                let status = R::step(&mut state, black_box(&s.q), black_box(&s.qd), &r[0], &r[1], &r[2], &mut tau);
                black_box((status, tau))
            })
        });
        g.bench_function("c", |b| {
            let mut state = C::init();
            let mut i = 0usize;
            b.iter(|| {
                let (s, r) = (&st[i % STATES], &refs[i % STATES]);
                i = i.wrapping_add(1);
                let mut tau = [0.0; N];
                let status = C::step(&mut state, black_box(&s.q), black_box(&s.qd), &r[0], &r[1], &r[2], &mut tau);
                black_box((status, tau))
            })
        });
        match reference_controller(name) {
            Some((common, law)) => {
                let ctl = RefController::new(&model, common, law);
                let vrefs: Vec<[DVector<f64>; 3]> =
                    refs.iter().map(|r| r.each_ref().map(|x| DVector::from_column_slice(x))).collect();
                g.bench_function("reference", |b| {
                    let mut state = ctl.init();
                    let mut i = 0usize;
                    b.iter(|| {
                        let (s, r) = (&st[i % STATES], &vrefs[i % STATES]);
                        i = i.wrapping_add(1);
                        black_box(ctl.step(&mut state, black_box(&s.vq), black_box(&s.vqd), &r[0], &r[1], &r[2]))
                    })
                });
            }
            None => eprintln!("{name}: no reference controller (could not redo the design); Rust and C only"),
        }
        g.finish();
    }
}

/// The reference implementation of the generated HOFA controller: the same design, redone from
/// the spec named in the generated file's banner.
fn reference_controller(
    name: &str,
) -> Option<(armgen_runtime::reference::control::Common, std::sync::Arc<dyn armgen_runtime::reference::control::Law>)> {
    let mut gen = armgen::Config::from_description(armgen_bench::description(name));
    gen.langs(&[armgen::Lang::C, armgen::Lang::Rust]);
    match armgen_bench::controller_spec(name) {
        Some(spec) => gen.controller(spec),
        None => gen.default_controller(),
    };
    let design = gen.controller_design().ok()??;
    Some((design.reference_common(), design.reference_law(armgen::control::Kind::of("hofa").unwrap())?))
}

fn all(c: &mut Criterion) {
    armgen_bench::visit(&mut Bench(c));
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_millis(1500))
        .sample_size(30);
    targets = all
}
criterion_main!(benches);
