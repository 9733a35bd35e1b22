/* The pavement's per-step outputs, see pavement_outputs.h. Element-wise terms keep the
 * order of numpy's expressions in fmus/pavement/model.py; the sums over modes are plain
 * loops (numpy's go through BLAS), so results agree with numpy to rounding. */
#include <math.h>

#include "pavement_outputs.h"

void pav_shapes(const pav_out_model *m, long n, const double *x, const double *y, double *sx,
                double *dsx, double *sy, double *cy)
{
    const long NM = m->NM, NN = m->NN;
    for (long i = 0; i < n; ++i) {
        const double xi = x[i], yi = y[i];
        for (long k = 0; k < NM; ++k) {
            const double ax = xi * m->alpha[k];        /* np.outer(x, alpha) */
            sx[i * NM + k] = sin(ax);
            dsx[i * NM + k] = cos(ax) * m->alpha[k];   /* np.cos(ax) * alpha */
        }
        for (long k = 0; k < NN; ++k) {
            const double gy = yi * m->gamma[k];
            sy[i * NN + k] = sin(gy);
            cy[i * NN + k] = cos(gy) * m->gamma[k];
        }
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
    for (long i = 0; i < n; ++i) {
        const double *sxi = sx + i * NM, *dsxi = dsx + i * NM, *syi = sy + i * NN;
        double wi = 0.0, rate = 0.0, slope = 0.0;
        for (long k = 0; k < NM; ++k) {
            const double r = dot(NN, U + k * NN, syi);
            const double rd = dot(NN, U_dot + k * NN, syi);
            wi += sxi[k] * r;
            rate += sxi[k] * rd;
            slope += dsxi[k] * r;
        }
        w[i] = wi;
        w_dot[i] = rate + vx[i] * slope;   /* rate + vx * slope */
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
    for (long i = 0; i < n; ++i) {
        const double *sxi = sx + i * NM, *dsxi = dsx + i * NM, *syi = sy + i * NN,
                     *cyi = cy + i * NN;
        double sxx = 0.0, syy = 0.0, sxy = 0.0;
        for (long k = 0; k < NM; ++k) {
            const double *row = U + k * NN;
            double r = 0.0, rg = 0.0, rc = 0.0;
            for (long l = 0; l < NN; ++l) {
                const double g2 = gamma[l] * gamma[l];   /* gamma ** 2 */
                r += row[l] * syi[l];
                rg += row[l] * (syi[l] * g2);            /* sy * g2 */
                rc += row[l] * cyi[l];
            }
            const double a2 = alpha[k] * alpha[k];       /* alpha ** 2 */
            sxx += (sxi[k] * a2) * r;                    /* (sx * a2) @ U */
            syy += sxi[k] * rg;
            sxy += dsxi[k] * rc;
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
