#!/usr/bin/env python3
"""Time per call of the observer update's certified fast path
(`<name>_step_envelope`, generated) against a plain hand-written, unguarded
C update of the same model, side by side in one process run.

The plain update is what one writes by hand from the spec's A, B and C:
the same arguments (parameters, state estimate, measurement, known input,
gain), the innovation e = C x - y, then each row of A x + B u + L e with
the entries of A and B computed from the parameters, no checks at all. The
generated side is the checked-in generated/c/<spec>.c (or, with
--polesynth, what that binary generates now). Both are compiled by gcc with
`-std=c99 -O2 -ffp-contract=off`, each in its own translation unit, and
called from a harness in a third one (nothing inlined into the timing
loop). The inputs cycle over 64 points inside the fast path's box: the
deadbeat gain at the spec's [values] (computed by the generated gain
function), states and measurement drawn by a fixed LCG within the box.

Before timing, the harness checks that the fast path returns 0 at every
point and agrees with the plain update to 1e-12 of the largest term (f64;
1e-5 for f32). Then 5 warm-up rounds and `--rounds` rounds of `--calls`
calls per side (the general update `<name>_step` a third side), rotating
which side goes first, timed in the thread's
CPU time (CLOCK_THREAD_CPUTIME_ID: a preemption on the shared machine does
not count); it prints the median ns per call of each side and the ratio of
the medians.

    python3 bench/step_vs_plain.py [--rounds 31] [--calls 100000] [--polesynth PATH]

Writes only under a temporary directory.
"""

import argparse
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CFLAGS = ["-std=c99", "-O2", "-ffp-contract=off"]

# The plain updates, for T = double and float (suffix S: "" or "_f32").
PLAIN = r"""
#include "pitch.h"
#include "roll_yaw.h"

/* roll/yaw: A = [[1, h, -Omega h, 0], [0, 1, 0, (Jz - Jy) Omega/Jx h],
   [Omega h, 0, 1, h], [0, -(Jz - Jx) Omega/Jy h, 0, 1]], C = [1 0 0 0]. */
void plain_roll_yaw@S(T Jx, T Jy, T Jz, T Omega, T h, const T x[4], const T y[1],
                      const T L[4], T xn[4])
{
    const T e = x[0] - y[0];
    const T oh = Omega * h;
    const T a24 = (Jz - Jy) * Omega / Jx * h;
    const T a42 = -(Jz - Jx) * Omega / Jy * h;
    const T x0 = x[0] + h * x[1] - oh * x[2] + L[0] * e;
    const T x1 = x[1] + a24 * x[3] + L[1] * e;
    const T x2 = oh * x[0] + x[2] + h * x[3] + L[2] * e;
    const T x3 = a42 * x[1] + x[3] + L[3] * e;
    xn[0] = x0;
    xn[1] = x1;
    xn[2] = x2;
    xn[3] = x3;
}

/* pitch: A = [[1, h], [0, 1]], B = [h^2/(2 Jz), h/Jz] with Jz = 238845,
   C = [1 0]. */
void plain_pitch@S(T h, const T x[2], const T y[1], const T u[1], const T L[2], T xn[2])
{
    const T e = x[0] - y[0];
    const T x0 = x[0] + h * x[1] + h * h / (T)477690 * u[0] + L[0] * e;
    const T x1 = x[1] + h / (T)238845 * u[0] + L[1] * e;
    xn[0] = x0;
    xn[1] = x1;
}
"""

HARNESS = r"""#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "pitch.h"
#include "roll_yaw.h"

#define POINTS 64

void plain_roll_yaw(double, double, double, double, double, const double *, const double *,
                    const double *, double *);
void plain_roll_yaw_f32(float, float, float, float, float, const float *, const float *,
                        const float *, float *);
void plain_pitch(double, const double *, const double *, const double *, const double *,
                 double *);
void plain_pitch_f32(float, const float *, const float *, const float *, const float *,
                     float *);

static unsigned long long lcg = 28;
static double uniform(double lo, double hi)
{
    lcg = lcg * 6364136223846793005ULL + 1442695040888963407ULL;
    return lo + (hi - lo) * (double)(lcg >> 11) / 9007199254740992.0;
}

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return (double)t.tv_sec * 1e9 + (double)t.tv_nsec;
}

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double median(double *v, int n)
{
    qsort(v, (size_t)n, sizeof *v, cmp);
    return v[n / 2];
}

static double ry_x[POINTS][4], ry_y[POINTS][1], ry_l[4], p_x[POINTS][2], p_y[POINTS][1],
    p_u[POINTS][1], p_l[2];
static float ry_xf[POINTS][4], ry_yf[POINTS][1], ry_lf[4], p_xf[POINTS][2], p_yf[POINTS][1],
    p_uf[POINTS][1], p_lf[2];
static const double JX = 77521, JY = 274021, JZ = 238845, OM = 0.00113, H = 0.5;
volatile double sink;

/* One side of one case: `calls` calls cycling over the points. */
#define LOOP(CALL, T)                                                                          \
    do {                                                                                       \
        T out[4] = {0, 0, 0, 0};                                                               \
        double acc = 0, t0 = now();                                                            \
        long i;                                                                                \
        for (i = 0; i < calls; i++) {                                                          \
            int k = (int)(i & (POINTS - 1));                                                   \
            CALL;                                                                              \
            acc += (double)out[0];                                                             \
        }                                                                                      \
        sink = acc;                                                                            \
        return (now() - t0) / (double)calls;                                                   \
    } while (0)

/* Side `v` of case `c`: 0 the plain update, 1 the fast path, 2 the
   general update. */
static double side(int c, int v, long calls)
{
    switch (c * 3 + v) {
    case 0: LOOP(plain_roll_yaw(JX, JY, JZ, OM, H, ry_x[k], ry_y[k], ry_l, out), double);
    case 1: LOOP(roll_yaw_step_envelope(JX, JY, JZ, OM, H, ry_x[k], ry_y[k], ry_l, out), double);
    case 2: LOOP(roll_yaw_step(JX, JY, JZ, OM, H, ry_x[k], ry_y[k], ry_l, out), double);
    case 3: LOOP(plain_roll_yaw_f32((float)JX, (float)JY, (float)JZ, (float)OM, (float)H, ry_xf[k], ry_yf[k], ry_lf, out), float);
    case 4: LOOP(roll_yaw_step_envelope_f32((float)JX, (float)JY, (float)JZ, (float)OM, (float)H, ry_xf[k], ry_yf[k], ry_lf, out), float);
    case 5: LOOP(roll_yaw_step_f32((float)JX, (float)JY, (float)JZ, (float)OM, (float)H, ry_xf[k], ry_yf[k], ry_lf, out), float);
    case 6: LOOP(plain_pitch(H, p_x[k], p_y[k], p_u[k], p_l, out), double);
    case 7: LOOP(pitch_step_envelope(H, p_x[k], p_y[k], p_u[k], p_l, out), double);
    case 8: LOOP(pitch_step(H, p_x[k], p_y[k], p_u[k], p_l, out), double);
    case 9: LOOP(plain_pitch_f32((float)H, p_xf[k], p_yf[k], p_uf[k], p_lf, out), float);
    case 10: LOOP(pitch_step_envelope_f32((float)H, p_xf[k], p_yf[k], p_uf[k], p_lf, out), float);
    default: LOOP(pitch_step_f32((float)H, p_xf[k], p_yf[k], p_uf[k], p_lf, out), float);
    }
}

static int check(const char *what, int rc, const double *a, const double *b, int n, double tol)
{
    int i;
    double scale = 1e-300, err = 0;
    for (i = 0; i < n; i++) {
        double d = a[i] - b[i];
        scale = scale > (a[i] < 0 ? -a[i] : a[i]) ? scale : (a[i] < 0 ? -a[i] : a[i]);
        err = err > (d < 0 ? -d : d) ? err : (d < 0 ? -d : d);
    }
    if (rc != 0 || err > tol * (scale > 1 ? scale : 1)) {
        fprintf(stderr, "%s: rc %d, plain and fast differ by %g\n", what, rc, err);
        return 0;
    }
    return 1;
}

int main(int argc, char **argv)
{
    static const char *names[4] = {"roll_yaw f64", "roll_yaw f32", "pitch f64", "pitch f32"};
    int rounds = argc > 1 ? atoi(argv[1]) : 31;
    long calls = argc > 2 ? atol(argv[2]) : 200000;
    double *t = malloc(sizeof(double) * (size_t)rounds * 12);
    int k, r, c, j;
    if (!t) return 1;
    if (roll_yaw_deadbeat(JX, JY, JZ, OM, H, ry_l) != 0) return 1;
    if (pitch_deadbeat(H, p_l) != 0) return 1;
    for (j = 0; j < 4; j++) ry_lf[j] = (float)ry_l[j];
    for (j = 0; j < 2; j++) p_lf[j] = (float)p_l[j];
    for (k = 0; k < POINTS; k++) {
        ry_x[k][0] = uniform(-0.4, 0.4); ry_x[k][1] = uniform(-0.008, 0.008);
        ry_x[k][2] = uniform(-0.4, 0.4); ry_x[k][3] = uniform(-0.008, 0.008);
        ry_y[k][0] = ry_x[k][0] + uniform(-1e-3, 1e-3);
        p_x[k][0] = uniform(-0.4, 0.4); p_x[k][1] = uniform(-0.008, 0.008);
        p_y[k][0] = p_x[k][0] + uniform(-1e-3, 1e-3); p_u[k][0] = uniform(-150, 150);
        for (j = 0; j < 4; j++) ry_xf[k][j] = (float)ry_x[k][j];
        for (j = 0; j < 2; j++) p_xf[k][j] = (float)p_x[k][j];
        ry_yf[k][0] = (float)ry_y[k][0]; p_yf[k][0] = (float)p_y[k][0];
        p_uf[k][0] = (float)p_u[k][0];
    }
    for (k = 0; k < POINTS; k++) {
        double a[4], b[4], af[4], bf[4];
        float of[4], pf[4];
        int rc, i;
        plain_roll_yaw(JX, JY, JZ, OM, H, ry_x[k], ry_y[k], ry_l, a);
        rc = roll_yaw_step_envelope(JX, JY, JZ, OM, H, ry_x[k], ry_y[k], ry_l, b);
        if (!check("roll_yaw f64", rc, a, b, 4, 1e-12)) return 1;
        plain_roll_yaw_f32((float)JX, (float)JY, (float)JZ, (float)OM, (float)H, ry_xf[k], ry_yf[k], ry_lf, pf);
        rc = roll_yaw_step_envelope_f32((float)JX, (float)JY, (float)JZ, (float)OM, (float)H, ry_xf[k], ry_yf[k], ry_lf, of);
        for (i = 0; i < 4; i++) { af[i] = pf[i]; bf[i] = of[i]; }
        if (!check("roll_yaw f32", rc, af, bf, 4, 1e-5)) return 1;
        plain_pitch(H, p_x[k], p_y[k], p_u[k], p_l, a);
        rc = pitch_step_envelope(H, p_x[k], p_y[k], p_u[k], p_l, b);
        if (!check("pitch f64", rc, a, b, 2, 1e-12)) return 1;
        plain_pitch_f32((float)H, p_xf[k], p_yf[k], p_uf[k], p_lf, pf);
        rc = pitch_step_envelope_f32((float)H, p_xf[k], p_yf[k], p_uf[k], p_lf, of);
        for (i = 0; i < 2; i++) { af[i] = pf[i]; bf[i] = of[i]; }
        if (!check("pitch f32", rc, af, bf, 2, 1e-5)) return 1;
    }
    for (r = 0; r < 5; r++)
        for (c = 0; c < 4; c++)
            for (j = 0; j < 3; j++) side(c, j, calls);
    for (r = 0; r < rounds; r++)
        for (c = 0; c < 4; c++)
            for (j = 0; j < 3; j++) {
                /* Rotate which side goes first. */
                int v = (j + r) % 3;
                t[(c * 3 + v) * rounds + r] = side(c, v, calls);
            }
    printf("| update | plain C (unguarded) | step_envelope | step (general) | fast / plain |\n"
           "|---|---:|---:|---:|---:|\n");
    for (c = 0; c < 4; c++) {
        double plain = median(t + (c * 3) * rounds, rounds);
        double fast = median(t + (c * 3 + 1) * rounds, rounds);
        double general = median(t + (c * 3 + 2) * rounds, rounds);
        printf("| %s | %.2f ns | %.2f ns | %.1f ns | %.2f |\n", names[c], plain, fast, general,
               fast / plain);
    }
    free(t);
    return 0;
}
"""


def run(cmd, **kw):
    r = subprocess.run(cmd, capture_output=True, text=True, **kw)
    if r.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed:\n{r.stdout}{r.stderr}")
    return r.stdout


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=31)
    ap.add_argument("--calls", type=int, default=100000)
    ap.add_argument("--polesynth", help="generate the C with this binary instead of "
                    "using the checked-in generated/c")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        if a.polesynth:
            for spec in ["pitch", "roll_yaw"]:
                run([a.polesynth, "generate", os.path.join(ROOT, "specs", spec + ".toml"),
                     "--out", tmp, "--lang", "c"])
            c_dir = os.path.join(tmp, "c")
        else:
            c_dir = os.path.join(ROOT, "generated", "c")
        plain = PLAIN.replace("@S", "").replace("T ", "double ").replace("(T)", "(double)")
        plain += PLAIN.split("\n", 3)[3].replace("@S", "_f32").replace("T ", "float ") \
            .replace("(T)", "(float)")
        sources = {"plain.c": plain, "harness.c": HARNESS}
        objs = []
        for name, text in sources.items():
            path = os.path.join(tmp, name)
            with open(path, "w") as f:
                f.write(text)
        for src in [os.path.join(c_dir, "pitch.c"), os.path.join(c_dir, "roll_yaw.c"),
                    os.path.join(tmp, "plain.c"), os.path.join(tmp, "harness.c")]:
            obj = os.path.join(tmp, os.path.basename(src) + ".o")
            run(["gcc", *CFLAGS, "-I", c_dir, "-c", src, "-o", obj])
            objs.append(obj)
        exe = os.path.join(tmp, "bench")
        run(["gcc", *objs, "-o", exe])
        print(f"gcc {' '.join(CFLAGS)}; {a.rounds} rounds of {a.calls} calls per side, medians")
        sys.stdout.write(run([exe, str(a.rounds), str(a.calls)]))


if __name__ == "__main__":
    main()
