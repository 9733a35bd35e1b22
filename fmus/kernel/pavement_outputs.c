/* The pavement's per-step outputs, see pavement_outputs.h. Element-wise terms keep the
 * order of numpy's expressions in fmus/pavement/model.py; the sums over modes are plain
 * loops (numpy's go through BLAS): the x modes summed first, by the step's register-blocked
 * product loops (pav_matmul_loops), so results agree with numpy to rounding. */
#include <math.h>

#include "pavement_kernel.h"
#include "pavement_outputs.h"

/* every RESEED-th mode's sine and cosine from sin/cos, the modes between by the angle
 * addition sin((k+1)a) = sin(ka) cos(a) + cos(ka) sin(a) (alpha_k = (k+1) alpha_0, which
 * PavementOutputsKernel checks), a quarter of the calls. RESEED = 4 keeps outputs as close
 * to the exact values (long double) as numpy in an ill-conditioned case of
 * tests/test_pavement_outputs_kernel.py (w_dot, 400x cancellation): 3.7e-13 vs numpy 4.3e-13
 * relative; RESEED = 8 gave 1.5e-12 */
#define RESEED 4

static void sin_cos_modes(long N, double z, const double *rate, double *s, double *c)
{
    const double step = z * rate[0], s1 = sin(step), c1 = cos(step);
    for (long k = 0; k < N; ++k) {
        if (k % RESEED == 0) {
            const double arg = z * rate[k];
            s[k] = sin(arg);
            c[k] = cos(arg);
        } else {
            s[k] = s[k - 1] * c1 + c[k - 1] * s1;
            c[k] = c[k - 1] * c1 - s[k - 1] * s1;
        }
    }
}

void pav_shapes(const pav_out_model *m, long n, const double *x, const double *y, double *sx,
                double *dsx, double *sy, double *cy)
{
    const long NM = m->NM, NN = m->NN;
    for (long i = 0; i < n; ++i) {
        double *sxi = sx + i * NM, *dsxi = dsx + i * NM, *syi = sy + i * NN, *cyi = cy + i * NN;
        sin_cos_modes(NM, x[i], m->alpha, sxi, dsxi);
        for (long k = 0; k < NM; ++k)
            dsxi[k] *= m->alpha[k];                     /* np.cos(ax) * alpha */
        sin_cos_modes(NN, y[i], m->gamma, syi, cyi);
        for (long k = 0; k < NN; ++k)
            cyi[k] *= m->gamma[k];                      /* np.cos(gy) * gamma */
    }
}

/* sum_n row[n] s[n] */
static inline double dot(long N, const double *row, const double *s)
{
    double acc = 0.0;
    for (long k = 0; k < N; ++k)
        acc += row[k] * s[k];
    return acc;
}

void pav_deflection(const pav_out_model *m, long n, const double *U, const double *U_dot,
                    const double *sx, const double *dsx, const double *sy, const double *vx,
                    double *w, double *w_dot)
{
    const long NM = m->NM, NN = m->NN;
    if (n <= 0) return;
    /* sx @ U, sx @ U_dot, dsx @ U of every point (n, NN), by the step's product loops */
    double su[n * NN], sud[n * NN], dsu[n * NN];
    pav_matmul_loops(sx, NM, U, NN, su, NN, n, NM, NN);
    pav_matmul_loops(sx, NM, U_dot, NN, sud, NN, n, NM, NN);
    pav_matmul_loops(dsx, NM, U, NN, dsu, NN, n, NM, NN);
    for (long i = 0; i < n; ++i) {
        const double *syi = sy + i * NN;
        w[i] = dot(NN, su + i * NN, syi);
        w_dot[i] = dot(NN, sud + i * NN, syi) + vx[i] * dot(NN, dsu + i * NN, syi);   /* rate + vx * slope */
    }
}

void pav_strains(const pav_out_model *m, long n, const double *U, const double *sx,
                 const double *dsx, const double *sy, const double *cy, double *eps1,
                 double *eps2)
{
    const long NM = m->NM, NN = m->NN;
    const double *alpha = m->alpha, *gamma = m->gamma;
    const double z1 = m->z_bottom[0], z2 = m->z_bottom[1];
    const double half_z1 = 0.5 * z1, half_z2 = 0.5 * z2, abs_z1 = fabs(z1), abs_z2 = fabs(z2);
    if (n <= 0) return;
    /* (sx * alpha ** 2) @ U, sx @ U, dsx @ U of every point (n, NN) */
    double sxa[n * NM], au[n * NN], su[n * NN], du[n * NN];
    for (long i = 0; i < n; ++i)
        for (long k = 0; k < NM; ++k)
            sxa[i * NM + k] = sx[i * NM + k] * (alpha[k] * alpha[k]);   /* sx * alpha ** 2 */
    pav_matmul_loops(sxa, NM, U, NN, au, NN, n, NM, NN);
    pav_matmul_loops(sx, NM, U, NN, su, NN, n, NM, NN);
    pav_matmul_loops(dsx, NM, U, NN, du, NN, n, NM, NN);
    for (long i = 0; i < n; ++i) {
        const double *syi = sy + i * NN, *cyi = cy + i * NN;
        const double *aui = au + i * NN, *sui = su + i * NN, *dui = du + i * NN;
        double sxx = 0.0, syy = 0.0, sxy = 0.0;
        for (long l = 0; l < NN; ++l) {
            sxx += aui[l] * syi[l];
            syy += sui[l] * (syi[l] * (gamma[l] * gamma[l]));   /* sy * gamma ** 2 */
            sxy += dui[l] * cyi[l];
        }
        const double xx = -sxx, yy = -syy, xy = sxy;
        /* principal_strain: 0.5 * z * (xx + yy) + abs(z) * hypot(0.5 * (xx - yy), xy) */
        const double sum = xx + yy, h = hypot(0.5 * (xx - yy), xy);
        eps1[i] = half_z1 * sum + abs_z1 * h;
        eps2[i] = half_z2 * sum + abs_z2 * h;
    }
}

long pav_first_off_plate(const pav_out_model *m, long n, const double *x, const double *y)
{
    const double L = m->L, B = m->B;
    for (long i = 0; i < n; ++i)
        if (!(0.0 <= x[i] && x[i] <= L && 0.0 <= y[i] && y[i] <= B))
            return i;
    return -1;
}

void pav_points_shapes(const pav_out_points *p)
{
    pav_shapes(p->m, p->n, p->x, p->y, p->sx, p->dsx, p->sy, p->cy);
}

void pav_points_deflection(const pav_out_points *p, const double *U, const double *U_dot)
{
    pav_deflection(p->m, p->n, U, U_dot, p->sx, p->dsx, p->sy, p->vx, p->out, p->out + p->n);
}

void pav_points_strains(const pav_out_points *p, const double *U)
{
    pav_strains(p->m, p->n, U, p->sx, p->dsx, p->sy, p->cy, p->out, p->out + p->n);
}
