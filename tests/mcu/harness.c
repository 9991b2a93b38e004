/*
 * Test harness for the generated C on a Cortex-M4F (QEMU mps2-an386), driven by tests/mcu.rs.
 *
 * Built once per robot with
 *   -DROBOT=<name>_f32 -DDOF=<n> -include <name>_f32.h    (the f32 dynamics)
 *   -DCONTROL=<name> -include <name>_control.h            (optional: the generated controller)
 *   -DCONTROL32=<name>_f32 -include <name>_f32_control.h  (optional, with CONTROL: the same
 *                                                          controllers generated in f32)
 * and an inputs.h written by the test (with CONTROL32 also a laws.h: one init and one step probe
 * per law and precision) (states as exact hex-float literals). It prints, over
 * semihosting, one line per result with every value as the hex bit pattern of its float
 * (8 digits) or double (16 digits), so the host compares exact values:
 *
 *   fn <function> <state> <values...>         the five dynamics functions on every state
 *   cost <function> <systick ticks>           ticks of one call (QEMU -icount: ticks ∝ instructions)
 *   stack <function> <bytes>                  stack high-water mark of one call (painted stack)
 *   loop <k> q.. qd.. ref(3n).. tau.. d_hat.. qdd..    closed loop: f64 HOFA step + f32 plant
 *   loop32 <k> q.. qd.. ref(3n).. tau.. d_hat.. qdd..  the same loop with the f32 HOFA step
 *   lawcost <law>_<f64|f32> <systick ticks>   worst ticks of one step of every law, both precisions
 *
 * This file is compiled with -ffp-contract=off: the plant integrator's float operations are then
 * exactly the ones the host replays. The generated code is compiled with the deployment flags.
 */
#include <stdint.h>

#include "inputs.h"
#include "semihosting.h"

#define CAT_(a, b) a##b
#define CAT(a, b) CAT_(a, b)
#define FN(f) CAT(ROBOT, CAT(_, f))
#define STR_(a) #a
#define STR(a) STR_(a)

/* ---- output: a line buffer flushed through SYS_WRITE0 ---- */

static char line[4096];
static unsigned len;

static void flush(void)
{
    line[len] = 0;
    sh_puts(line);
    len = 0;
}

static void put(const char *s)
{
    while (*s) {
        if (len + 2 >= sizeof line) {
            flush();
        }
        line[len++] = *s++;
    }
}

static void put_hex(uint64_t v, int digits)
{
    char b[20];
    b[0] = ' ';
    for (int i = 0; i < digits; ++i) {
        unsigned d = (unsigned)(v >> (4 * (digits - 1 - i))) & 15u;
        b[1 + i] = (char)(d < 10 ? '0' + d : 'a' + d - 10);
    }
    b[1 + digits] = 0;
    put(b);
}

static void put_u32(uint32_t v)
{
    char b[12];
    int i = 11;
    b[i] = 0;
    do {
        b[--i] = (char)('0' + v % 10u);
        v /= 10u;
    } while (v);
    put(" ");
    put(b + i);
}

static void put_floats(const float *x, int n)
{
    for (int i = 0; i < n; ++i) {
        union { float f; uint32_t u; } c = { x[i] };
        put_hex(c.u, 8);
    }
}

static void end_line(void)
{
    put("\n");
    flush();
}

/* ---- cost (SysTick under QEMU -icount) and stack (painted) probes ---- */

#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)

static uint32_t ticks(void (*fn)(void))
{
    uint32_t a = SYST_CVR;
    fn();
    uint32_t b = SYST_CVR;
    return (a - b) & 0xFFFFFFu; /* SysTick counts down, 24 bits */
}

#define PAINT_BYTES 32768u
#define PATTERN 0xA5C3E1F7u

/* Paints PAINT_BYTES below the current stack pointer, calls fn, and returns how deep fn's stack
 * reached (the lowest word that no longer holds the pattern). */
__attribute__((noinline)) static uint32_t stack_depth(void (*fn)(void))
{
    uint32_t sp;
    __asm__ volatile("mov %0, sp" : "=r"(sp));
    volatile uint32_t *lo = (volatile uint32_t *)(sp - PAINT_BYTES);
    volatile uint32_t *hi = (volatile uint32_t *)sp; /* below sp is free: fn's frames go there */
    for (volatile uint32_t *p = lo; p < hi; ++p) {
        *p = PATTERN;
    }
    fn();
    volatile uint32_t *p = lo;
    while (p < hi && *p == PATTERN) {
        ++p;
    }
    return p == hi ? 0u : sp - (uint32_t)(uintptr_t)p;
}

/* ---- the dynamics functions on the fixed states ---- */

static float q[DOF], qd[DOF], x[DOF], out[DOF * DOF];

static void call_none(void) {}
static void call_mm(void) { FN(mass_matrix)(q, out); }
static void call_cm(void) { FN(coriolis_matrix)(q, qd, out); }
static void call_g(void) { FN(gravity)(q, out); }
static void call_id(void) { FN(inverse_dynamics)(q, qd, x, out); }
static void call_fd(void) { FN(forward_dynamics)(q, qd, x, out); }

struct probe {
    const char *name;
    void (*fn)(void);
    int n_out;
};

static const struct probe probes[] = {
    { "none", call_none, 0 },
    { "mass_matrix", call_mm, DOF * DOF },
    { "coriolis_matrix", call_cm, DOF * DOF },
    { "gravity", call_g, DOF },
    { "inverse_dynamics", call_id, DOF },
    { "forward_dynamics", call_fd, DOF },
};
#define N_PROBES (int)(sizeof probes / sizeof probes[0])
static uint32_t worst_ticks[N_PROBES], worst_stack[N_PROBES];

static void load(int k, const float (*third)[DOF])
{
    for (int i = 0; i < DOF; ++i) {
        q[i] = in_q[k][i];
        qd[i] = in_qd[k][i];
        x[i] = third[k][i];
    }
}

static void functions(void)
{
    for (int k = 0; k < N_STATES; ++k) {
        for (int f = 0; f < N_PROBES; ++f) {
            const struct probe *p = &probes[f];
            load(k, p->fn == call_fd ? in_tau : in_qdd);
            uint32_t s = stack_depth(p->fn);
            uint32_t t = ticks(p->fn);
            worst_stack[f] = s > worst_stack[f] ? s : worst_stack[f];
            worst_ticks[f] = t > worst_ticks[f] ? t : worst_ticks[f];
            if (p->n_out) {
                put("fn ");
                put(p->name);
                put_u32((uint32_t)k);
                put_floats(out, p->n_out);
                end_line();
            }
        }
    }
    for (int f = 0; f < N_PROBES; ++f) {
        put("cost ");
        put(probes[f].name);
        put_u32(worst_ticks[f]);
        end_line();
        put("stack ");
        put(probes[f].name);
        put_u32(worst_stack[f]);
        end_line();
    }
}

/* ---- closed loop: generated controller + f32 plant (forward dynamics, semi-implicit Euler) ---- */

#ifdef CONTROL
static void put_doubles(const double *x, int n)
{
    for (int i = 0; i < n; ++i) {
        union { double d; uint64_t u; } c = { x[i] };
        put_hex(c.u, 16);
    }
}

#define CTL(f) CAT(CONTROL, CAT(_hofa_, f))

static CAT(CONTROL, _hofa_state) ctl;
static double cq[DOF], cqd[DOF], ref[3][DOF], tau[DOF], d_hat[DOF];
static uint32_t ctl_status;

static void call_step(void)
{
    ctl_status = CTL(step)(&ctl, cq, cqd, ref[0], ref[1], ref[2], tau, d_hat);
}

/* Minimum-jerk reference from loop_qa to loop_qb over LOOP_T seconds (then held), in double. */
static void reference(double t)
{
    double s = t / LOOP_T;
    if (s > 1.0) {
        s = 1.0;
    }
    const double s2 = s * s, s3 = s2 * s;
    const double p = s3 * (10.0 + s * (-15.0 + 6.0 * s));
    const double v = s2 * (30.0 + s * (-60.0 + 30.0 * s)) / LOOP_T;
    const double a = s * (60.0 + s * (-180.0 + 120.0 * s)) / (LOOP_T * LOOP_T);
    for (int i = 0; i < DOF; ++i) {
        const double delta = (double)loop_qb[i] - (double)loop_qa[i];
        ref[0][i] = (double)loop_qa[i] + delta * p;
        ref[1][i] = delta * v;
        ref[2][i] = delta * a;
    }
}

static void closed_loop(void)
{
    float pq[DOF], pqd[DOF], ptau[DOF], pqdd[DOF];
    uint32_t worst_ticks = 0, worst_stack = 0;
    for (int i = 0; i < DOF; ++i) {
        pq[i] = loop_q0[i];
        pqd[i] = 0.0f;
    }
    CTL(init)(&ctl);
    for (int k = 0; k < LOOP_STEPS; ++k) {
        for (int i = 0; i < DOF; ++i) {
            cq[i] = (double)pq[i];
            cqd[i] = (double)pqd[i];
        }
        reference((double)k * LOOP_DT);
        uint32_t t = ticks(call_step);
        worst_ticks = t > worst_ticks ? t : worst_ticks;
        /* The plant is M q'' + C q' + G = B u + d: the command u through the input matrix. */
        for (int i = 0; i < DOF; ++i) {
            double bu = 0.0;
            for (int j = 0; j < DOF; ++j) {
                bu += loop_b[i][j] * tau[j];
            }
            ptau[i] = (float)bu + loop_dist[i];
        }
        FN(forward_dynamics)(pq, pqd, ptau, pqdd);
        put("loop");
        put_u32((uint32_t)k);
        put_u32(ctl_status);
        put_floats(pq, DOF);
        put_floats(pqd, DOF);
        put_doubles(ref[0], 3 * DOF);
        put_doubles(tau, DOF);
        put_doubles(d_hat, DOF);
        put_floats(pqdd, DOF);
        end_line();
        for (int i = 0; i < DOF; ++i) {
            pqd[i] = pqd[i] + LOOP_DT_F * pqdd[i];
            pq[i] = pq[i] + LOOP_DT_F * pqd[i];
        }
    }
    /* Stack of one more step, from the final state (painting does not change the result). */
    worst_stack = stack_depth(call_step);
    put("cost hofa_step");
    put_u32(worst_ticks);
    end_line();
    put("stack hofa_step");
    put_u32(worst_stack);
    end_line();
}
#endif

#ifdef CONTROL32
#define CTL32(f) CAT(CONTROL32, CAT(_hofa_, f))

static CAT(CONTROL32, _hofa_state) ctl32;
static float fq[DOF], fqd[DOF], fref[3][DOF], ftau[DOF], fd_hat[DOF];

static void call_step32(void)
{
    ctl_status = CTL32(step)(&ctl32, fq, fqd, fref[0], fref[1], fref[2], ftau, fd_hat);
}

/* The same closed loop with the f32 HOFA step: measurements, reference and torque in float
 * (the reference computed in double as above, then rounded). */
static void closed_loop32(void)
{
    float pq[DOF], pqd[DOF], ptau[DOF], pqdd[DOF];
    uint32_t worst_ticks = 0, worst_stack = 0;
    for (int i = 0; i < DOF; ++i) {
        pq[i] = loop_q0[i];
        pqd[i] = 0.0f;
    }
    CTL32(init)(&ctl32);
    for (int k = 0; k < LOOP_STEPS; ++k) {
        for (int i = 0; i < DOF; ++i) {
            fq[i] = pq[i];
            fqd[i] = pqd[i];
        }
        reference((double)k * LOOP_DT);
        for (int j = 0; j < 3; ++j) {
            for (int i = 0; i < DOF; ++i) {
                fref[j][i] = (float)ref[j][i];
            }
        }
        uint32_t t = ticks(call_step32);
        worst_ticks = t > worst_ticks ? t : worst_ticks;
        for (int i = 0; i < DOF; ++i) {
            double bu = 0.0;
            for (int j = 0; j < DOF; ++j) {
                bu += loop_b[i][j] * (double)ftau[j];
            }
            ptau[i] = (float)bu + loop_dist[i];
        }
        FN(forward_dynamics)(pq, pqd, ptau, pqdd);
        put("loop32");
        put_u32((uint32_t)k);
        put_u32(ctl_status);
        put_floats(pq, DOF);
        put_floats(pqd, DOF);
        put_floats(fref[0], 3 * DOF);
        put_floats(ftau, DOF);
        put_floats(fd_hat, DOF);
        put_floats(pqdd, DOF);
        end_line();
        for (int i = 0; i < DOF; ++i) {
            pqd[i] = pqd[i] + LOOP_DT_F * pqdd[i];
            pq[i] = pq[i] + LOOP_DT_F * pqd[i];
        }
    }
    worst_stack = stack_depth(call_step32);
    put("cost hofa_f32_step");
    put_u32(worst_ticks);
    end_line();
    put("stack hofa_f32_step");
    put_u32(worst_stack);
    end_line();
}

#include "laws.h"

/* Every law in both precisions: LAW_STEPS steps from the loop's start along the reference, the
 * worst ticks of one step. */
static void law_costs(void)
{
    for (int p = 0; p < N_LAW_PROBES; ++p) {
        uint32_t worst = 0;
        law_probes[p].init();
        for (int k = 0; k < LAW_STEPS; ++k) {
            reference((double)k * LOOP_DT);
            for (int i = 0; i < DOF; ++i) {
                cq[i] = (double)loop_q0[i];
                cqd[i] = 0.0;
                fq[i] = loop_q0[i];
                fqd[i] = 0.0f;
                for (int j = 0; j < 3; ++j) {
                    fref[j][i] = (float)ref[j][i];
                }
            }
            uint32_t t = ticks(law_probes[p].step);
            worst = t > worst ? t : worst;
        }
        put("lawcost ");
        put(law_probes[p].name);
        put_u32(worst);
        end_line();
    }
}
#endif

int main(void)
{
    SYST_RVR = 0xFFFFFFu;
    SYST_CVR = 0u;
    SYST_CSR = 5u; /* enabled, processor clock, no interrupt */
    put("robot " STR(ROBOT));
    end_line();
    functions();
#ifdef CONTROL
    closed_loop();
#endif
#ifdef CONTROL32
    closed_loop32();
    law_costs();
#endif
    put("done");
    end_line();
    return 0;
}
