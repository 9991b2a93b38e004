//! Example firmware: the generated controller of the seed arm (`armgen_generated::sagittarius_control`,
//! the HOFA law with the disturbance observer) closing a 1 kHz loop around a simulated plant
//! (the generated single-precision forward dynamics `armgen_generated::sagittarius_f32`), with
//! a constant disturbance torque, tracking a minimum-jerk move.
//!
//! On a microcontroller (`target_os = "none"`, e.g. `thumbv7em-none-eabihf`) it is a `no_std`,
//! `no_main` binary on `cortex-m-rt`, linked for QEMU's `mps2-an386` (Cortex-M4F, see
//! `memory.x`); it reports over ARM semihosting and exits with the loop's verdict:
//!
//! ```sh
//! cargo build --release -p armgen-firmware --target thumbv7em-none-eabihf
//! qemu-system-arm -machine mps2-an386 -cpu cortex-m4 -nographic -semihosting-config enable=on,target=native \
//!     -icount shift=7 -kernel target/thumbv7em-none-eabihf/release/armgen-firmware
//! ```
//!
//! With the feature `f32-controller` the controller is the same HOFA law generated in single
//! precision (`armgen_generated::sagittarius_f32_control`, from `--precision f32`: about 25×
//! fewer instructions per step on the M4F, whose FPU has no double): measurements, torque and
//! estimate are then f32, the reference is computed in f64 and rounded. That module exists once
//! `generated/bundled.toml` gives sagittarius `controller_precision = ["f64", "f32"]`.
//!
//! On the host it runs the same loop as an ordinary program (`cargo run -p armgen-firmware`).
//! Nothing here allocates; the loop's state is a few arrays on the stack.
#![cfg_attr(target_os = "none", no_std)]
#![cfg_attr(target_os = "none", no_main)]
#![warn(missing_docs)]

#[cfg(not(feature = "f32-controller"))]
use armgen_generated::sagittarius_control::hofa::Hofa;
use armgen_generated::sagittarius_f32;
#[cfg(feature = "f32-controller")]
use armgen_generated::sagittarius_f32_control::hofa::Hofa;
use armgen_runtime::control::Controller;

/// The controller's scalar.
#[cfg(not(feature = "f32-controller"))]
type Real = f64;
/// The controller's scalar.
#[cfg(feature = "f32-controller")]
type Real = f32;

/// Joints.
const N: usize = sagittarius_f32::DOF;
/// Samples (1 s at the controller's 1 kHz).
const STEPS: usize = 1000;
/// Duration of the move (s).
const MOVE_T: f64 = 0.5;
/// Start and end of the move (rad).
const QA: [f32; N] = [0.1, -0.1, 0.1, -0.1, 0.1, -0.1];
const QB: [f32; N] = [0.5, 0.3, -0.2, 0.2, -0.3, 0.4];
/// Initial error of the plant (rad).
const Q0_OFFSET: f32 = 0.02;
/// Constant disturbance torque on the plant (N m); the observer should estimate it.
const DIST: [f32; N] = [0.5, -1.0, 0.5, 0.2, 0.1, 0.05];

/// What the loop measured.
pub struct Summary {
    /// Samples run.
    pub steps: usize,
    /// Union of the controller's status bits.
    pub status: u32,
    /// max |q − q_ref| over the last 0.2 s (rad).
    pub track: f64,
    /// max |d̂ − d| at the end (N m).
    pub observer: f64,
    /// Worst clock ticks of one controller step and of one plant evaluation.
    pub ticks: (u32, u32),
}

/// Minimum-jerk reference at time `t`: position, velocity, acceleration.
fn reference(t: f64) -> ([f64; N], [f64; N], [f64; N]) {
    let s = (t / MOVE_T).min(1.0);
    let (s2, s3) = (s * s, s * s * s);
    let p = s3 * (10.0 + s * (-15.0 + 6.0 * s));
    let v = s2 * (30.0 + s * (-60.0 + 30.0 * s)) / MOVE_T;
    let a = s * (60.0 + s * (-180.0 + 120.0 * s)) / (MOVE_T * MOVE_T);
    let (mut q, mut qd, mut qdd) = ([0.0; N], [0.0; N], [0.0; N]);
    for i in 0..N {
        let delta = QB[i] as f64 - QA[i] as f64;
        q[i] = QA[i] as f64 + delta * p;
        qd[i] = delta * v;
        qdd[i] = delta * a;
    }
    (q, qd, qdd)
}

/// Runs the loop; `clock` reads a down-counting tick counter (SysTick on the MCU).
// (The casts to and from `Real` are no-ops in one of the two precisions.)
#[allow(clippy::unnecessary_cast, clippy::useless_conversion)]
pub fn run(clock: &mut dyn FnMut() -> u32) -> Summary {
    let dt = <Hofa as Controller<N, Real>>::DT;
    let mut state = Hofa::init();
    let mut q = QA.map(|x| x + Q0_OFFSET);
    let mut qd = [0.0f32; N];
    let mut summary = Summary { steps: 0, status: 0, track: 0.0, observer: 0.0, ticks: (0, 0) };
    for k in 0..STEPS {
        let t = k as f64 * dt;
        let (r, rd, rdd) = reference(t);
        let (qm, qdm) = (q.map(Real::from), qd.map(Real::from));
        let (r, rd, rdd) = (r.map(|x| x as Real), rd.map(|x| x as Real), rdd.map(|x| x as Real));
        let mut tau: [Real; N] = [0.0; N];
        let t0 = clock();
        let status = Hofa::step(&mut state, &qm, &qdm, &r, &rd, &rdd, &mut tau);
        let t1 = clock();
        summary.status |= status.0;
        // The plant: M q̈ + C q̇ + G = τ + d in single precision, semi-implicit Euler.
        let mut applied = [0.0f32; N];
        for i in 0..N {
            applied[i] = tau[i] as f32 + DIST[i];
        }
        let mut qdd = [0.0f32; N];
        let t2 = clock();
        sagittarius_f32::forward_dynamics(&q, &qd, &applied, &mut qdd);
        let t3 = clock();
        summary.ticks.0 = summary.ticks.0.max(t0.wrapping_sub(t1) & 0xFF_FFFF);
        summary.ticks.1 = summary.ticks.1.max(t2.wrapping_sub(t3) & 0xFF_FFFF);
        for i in 0..N {
            qd[i] += dt as f32 * qdd[i];
            q[i] += dt as f32 * qd[i];
        }
        if t >= 0.8 {
            let (r, _, _) = reference(t + dt);
            for i in 0..N {
                summary.track = summary.track.max((q[i] as f64 - r[i]).abs());
            }
        }
        summary.steps += 1;
    }
    let d_hat = Hofa::disturbance_estimate(&state);
    for i in 0..N {
        summary.observer = summary.observer.max((f64::from(d_hat[i]) - f64::from(DIST[i])).abs());
    }
    summary
}

/// The loop's verdict: no fault bit, tracking within 1 mrad after the move, and the observer's
/// estimate within 0.01 N m of the disturbance.
pub fn passed(s: &Summary) -> bool {
    s.steps == STEPS && s.status == 0 && s.track < 1e-3 && s.observer < 1e-2
}

#[cfg(not(target_os = "none"))]
fn main() {
    let s = run(&mut || 0);
    println!(
        "armgen-firmware (host): {} steps, status {}, max |q - q_ref| after 0.8 s {:.2e} rad, |d_hat - d| {:.2e} N m",
        s.steps, s.status, s.track, s.observer
    );
    if !passed(&s) {
        std::process::exit(1);
    }
}

#[cfg(target_os = "none")]
mod mcu {
    //! Start-up (cortex-m-rt), SysTick, semihosting output and exit, and the panic handler.

    use core::fmt::Write;

    /// ARM semihosting call (`bkpt 0xab`).
    fn semihosting(op: u32, arg: usize) -> u32 {
        let r: u32;
        // SAFETY: the semihosting trap reads only `arg`'s block; under QEMU with
        // `-semihosting-config enable=on` the host services it, on hardware a debugger must.
        unsafe { core::arch::asm!("bkpt 0xab", inout("r0") op => r, in("r1") arg, options(nostack)) };
        r
    }

    /// A line buffer written to the host console with SYS_WRITE0.
    struct Console {
        buf: [u8; 256],
        len: usize,
    }

    impl Write for Console {
        fn write_str(&mut self, s: &str) -> core::fmt::Result {
            for &b in s.as_bytes() {
                if self.len + 1 >= self.buf.len() {
                    self.flush();
                }
                self.buf[self.len] = b;
                self.len += 1;
            }
            Ok(())
        }
    }

    impl Console {
        fn flush(&mut self) {
            self.buf[self.len] = 0;
            semihosting(0x04, self.buf.as_ptr() as usize);
            self.len = 0;
        }
    }

    /// SYS_EXIT: QEMU exits 0 (ADP_Stopped_ApplicationExit) or 1.
    fn exit(ok: bool) -> ! {
        semihosting(0x18, if ok { 0x20026 } else { 0x20023 });
        loop {
            core::hint::spin_loop();
        }
    }

    const SYST_CSR: *mut u32 = 0xE000_E010 as *mut u32;
    const SYST_RVR: *mut u32 = 0xE000_E014 as *mut u32;
    const SYST_CVR: *mut u32 = 0xE000_E018 as *mut u32;

    #[cortex_m_rt::entry]
    fn main() -> ! {
        // SAFETY: SysTick's registers; nothing else uses the timer.
        unsafe {
            SYST_RVR.write_volatile(0xFF_FFFF);
            SYST_CVR.write_volatile(0);
            SYST_CSR.write_volatile(5); // enabled, processor clock, no interrupt
        }
        // SAFETY: reading the current value register has no side effect.
        let s = super::run(&mut || unsafe { SYST_CVR.read_volatile() });
        let mut c = Console { buf: [0; 256], len: 0 };
        let _ = writeln!(
            c,
            "armgen-firmware: {} steps, status {}, max |q - q_ref| after 0.8 s {:.2e} rad, |d_hat - d| {:.2e} N m",
            s.steps, s.status, s.track, s.observer
        );
        let _ = writeln!(c, "systick ticks: controller step {}, plant forward dynamics {}", s.ticks.0, s.ticks.1);
        c.flush();
        exit(super::passed(&s))
    }

    #[panic_handler]
    fn panic(_: &core::panic::PanicInfo) -> ! {
        let mut c = Console { buf: [0; 256], len: 0 };
        let _ = c.write_str("armgen-firmware: panic\n");
        c.flush();
        exit(false)
    }
}
