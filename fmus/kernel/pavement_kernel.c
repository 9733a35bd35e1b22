/* One internal step of the pavement (fmus/pavement/model.py, fmus/pavement/unit.py) in C.
 *
 * The pure-numpy model is the reference definition; this file restates
 * PavementUnit._step_once for the configurations listed in fmus/kernel/__init__.py:
 *
 *   R      = sum_i (sx_i * patch_x) (F_i sy_i * patch_y)          (modal_load)
 *   force, topping = k_linear U + nonlinear, k_plate_top U + bending (internal_force)
 *   a      = ((R - c U' - force) - X1 - X2) / m                     (acceleration)
 *   X+     = X + gain_k (X + modulus_k g),  g = topping / E1        (RK4 step_linear)
 *   U+, U'+ by Zhai's quick-direct method                            (QuickDirect.advance)
 *
 * with g taken at U_n ("start") or at (U_n + U_{n+1}) / 2 ("midpoint"). Element-wise
 * expressions keep numpy's left-to-right order; compile with -ffp-contract=off so that
 * no multiply-add is fused. The matrix products are plain loops (numpy uses BLAS), so
 * results agree with numpy to rounding, not bit for bit (docs/performance.md).
 *
 * Arrays are C-ordered doubles; sizes in the comments. Nothing here allocates.
 */
#include "pavement_kernel.h"

int pav_kernel_version(void) { return PAV_KERNEL_VERSION; }

long pav_workspace_size(const pav_model *m)
{
    long mn = m->NM * m->NN, grid = m->nx1 * m->ny1;
    long full = m->full ? (m->nx1 * m->NN + 4 * grid + 6 * grid + m->NM * m->ny1 + 2 * mn) : 0;
    return 6 * mn + full;
}

/* out (rows, cols) = left (rows, inner) @ right (inner, cols), summed over inner in order;
 * four rows at a time so that each element of `right` is loaded once per four rows */
static void matmul(const double *restrict left, const double *restrict right,
                   double *restrict out, long rows, long inner, long cols)
{
    long i = 0;
    for (; i + 4 <= rows; i += 4) {
        double *restrict o0 = out + i * cols, *restrict o1 = o0 + cols;
        double *restrict o2 = o1 + cols, *restrict o3 = o2 + cols;
        for (long j = 0; j < cols; ++j) o0[j] = o1[j] = o2[j] = o3[j] = 0.0;
        for (long k = 0; k < inner; ++k) {
            const double l0 = left[i * inner + k], l1 = left[(i + 1) * inner + k];
            const double l2 = left[(i + 2) * inner + k], l3 = left[(i + 3) * inner + k];
            const double *restrict r = right + k * cols;
            for (long j = 0; j < cols; ++j) {
                const double rj = r[j];
                o0[j] += l0 * rj;
                o1[j] += l1 * rj;
                o2[j] += l2 * rj;
                o3[j] += l3 * rj;
            }
        }
    }
    for (; i < rows; ++i) {
        double *restrict o = out + i * cols;
        for (long j = 0; j < cols; ++j) o[j] = 0.0;
        for (long k = 0; k < inner; ++k) {
            const double l = left[i * inner + k];
            const double *restrict r = right + k * cols;
            for (long j = 0; j < cols; ++j) o[j] += l * r[j];
        }
    }
}


/* out (G, C) = S (G, M) @ c (M, C), S grid-major (synth_left) */
static void sym_synth_left(const struct sym_op *op, long G, const double *c, double *out,
                           long C, double *work)
{
    const long hh = (G + 1) / 2, half = G / 2;
    double *cp = work, *cm = cp + op->Mp * C, *e = cm + op->Mm * C, *o = e + hh * C;
    for (long i = 0; i < op->Mp; ++i)
        for (long j = 0; j < C; ++j) cp[i * C + j] = c[op->idx_p[i] * C + j];
    for (long i = 0; i < op->Mm; ++i)
        for (long j = 0; j < C; ++j) cm[i * C + j] = c[op->idx_m[i] * C + j];
    matmul(op->p, cp, e, hh, op->Mp, C);
    matmul(op->m, cm, o, hh, op->Mm, C);
    for (long r = 0; r < hh; ++r)
        for (long j = 0; j < C; ++j) {
            out[r * C + j] = e[r * C + j] + o[r * C + j];
            if (r < half) out[(G - 1 - r) * C + j] = e[r * C + j] - o[r * C + j];
        }
}

/* out (C, G) = c (C, M) @ R (M, G), R mode-major (synth_right) */
static void sym_synth_right(const struct sym_op *op, long G, const double *c, double *out,
                            long C, long M, double *work)
{
    const long hh = (G + 1) / 2, half = G / 2;
    double *cp = work, *cm = cp + C * op->Mp, *e = cm + C * op->Mm, *o = e + C * hh;
    for (long i = 0; i < C; ++i) {
        for (long k = 0; k < op->Mp; ++k) cp[i * op->Mp + k] = c[i * M + op->idx_p[k]];
        for (long k = 0; k < op->Mm; ++k) cm[i * op->Mm + k] = c[i * M + op->idx_m[k]];
    }
    matmul(cp, op->p, e, C, op->Mp, hh);
    matmul(cm, op->m, o, C, op->Mm, hh);
    for (long i = 0; i < C; ++i)
        for (long r = 0; r < hh; ++r) {
            out[i * G + r] = e[i * hh + r] + o[i * hh + r];
            if (r < half) out[i * G + G - 1 - r] = e[i * hh + r] - o[i * hh + r];
        }
}

/* out (M, C) = P (M, G) @ F (G, C), P mode-major (proj_left) */
static void sym_proj_left(const struct sym_op *op, long G, const double *F, double *out,
                          long C, double *work)
{
    const long hh = (G + 1) / 2, half = G / 2;
    double *fp = work, *fm = fp + hh * C, *rp = fm + hh * C, *rm = rp + op->Mp * C;
    for (long r = 0; r < hh; ++r)
        for (long j = 0; j < C; ++j) {
            const double a = F[r * C + j];
            const double b = (r < half) ? F[(G - 1 - r) * C + j] : 0.0;
            fp[r * C + j] = a + b;
            fm[r * C + j] = a - b;
        }
    matmul(op->p, fp, rp, op->Mp, hh, C);
    matmul(op->m, fm, rm, op->Mm, hh, C);
    for (long i = 0; i < op->Mp; ++i)
        for (long j = 0; j < C; ++j) out[op->idx_p[i] * C + j] = rp[i * C + j];
    for (long i = 0; i < op->Mm; ++i)
        for (long j = 0; j < C; ++j) out[op->idx_m[i] * C + j] = rm[i * C + j];
}

/* out (R, M) = H (R, G) @ Q (G, M), Q grid-major (proj_right) */
static void sym_proj_right(const struct sym_op *op, long G, const double *H, double *out,
                           long R, long M, double *work)
{
    const long hh = (G + 1) / 2, half = G / 2;
    double *fp = work, *fm = fp + R * hh, *rp = fm + R * hh, *rm = rp + R * op->Mp;
    for (long i = 0; i < R; ++i)
        for (long r = 0; r < hh; ++r) {
            const double a = H[i * G + r];
            const double b = (r < half) ? H[i * G + G - 1 - r] : 0.0;
            fp[i * hh + r] = a + b;
            fm[i * hh + r] = a - b;
        }
    matmul(fp, op->p, rp, R, hh, op->Mp);
    matmul(fm, op->m, rm, R, hh, op->Mm);
    for (long i = 0; i < R; ++i) {
        for (long k = 0; k < op->Mp; ++k) out[i * M + op->idx_p[k]] = rp[i * op->Mp + k];
        for (long k = 0; k < op->Mm; ++k) out[i * M + op->idx_m[k]] = rm[i * op->Mm + k];
    }
}

/* bending, foundation (NM, NN): the exact projection of the nonlinear terms
 * (PavementModel._nonlinear_full). */
static void nonlinear_full(const pav_model *m, const double *U, double *bending,
                           double *foundation, double *work)
{
    const long NM = m->NM, NN = m->NN, nx1 = m->nx1, ny1 = m->ny1, grid = nx1 * ny1;
    double *tmp = work;                      /* (nx1, NN) */
    double *fields = tmp + nx1 * NN;         /* (4, nx1, ny1) */
    double *moments = fields + 4 * grid;     /* (6, nx1, ny1) */
    double *half = moments + 6 * grid;       /* (NM, ny1) */
    double *projected = half + NM * ny1;     /* (NM, NN) */
    for (long k = 0; k < 4; ++k) {
        if (m->ops) {
            sym_synth_left(m->ops + k, nx1, U, tmp, NN, m->pwork);
            sym_synth_right(m->ops + 4 + k, ny1, tmp, fields + k * grid, nx1, NN, m->pwork);
        } else {
            matmul(m->synth_left + k * nx1 * NM, U, tmp, nx1, NM, NN);
            matmul(tmp, m->synth_right + k * NN * ny1, fields + k * grid, nx1, NN, ny1);
        }
    }
    /* the non-zero entries of the moment map (6, 8) of the powers
     * (xx^2, yy^2, xy^2, w^2, xx^3, yy^3, xy^3, w^3); fmus/kernel checks the pattern */
    const double *mm = m->moment_map;
    const double *restrict xx = fields, *restrict yy = fields + grid;
    const double *restrict xy = fields + 2 * grid, *restrict w = fields + 3 * grid;
    double *restrict m0 = moments, *restrict m1 = m0 + grid, *restrict m2 = m1 + grid;
    double *restrict m3 = m2 + grid, *restrict m4 = m3 + grid, *restrict m5 = m4 + grid;
    for (long p = 0; p < grid; ++p) {
        const double xx2 = xx[p] * xx[p], yy2 = yy[p] * yy[p], xy2 = xy[p] * xy[p];
        const double w2 = w[p] * w[p];
        const double xx3 = xx2 * xx[p], yy3 = yy2 * yy[p], xy3 = xy2 * xy[p], w3 = w2 * w[p];
        m0[p] = mm[0] * xx2 + mm[1] * yy2;
        m1[p] = mm[8] * xx2 + mm[9] * yy2;
        m2[p] = mm[16 + 4] * xx3 + mm[16 + 5] * yy3;
        m3[p] = mm[24 + 4] * xx3 + mm[24 + 5] * yy3;
        m4[p] = mm[32 + 2] * xy2 + mm[32 + 6] * xy3;
        m5[p] = mm[40 + 7] * w3;
    }
    for (long j = 0; j < 6; ++j) {
        double *target = (j < 5) ? projected : foundation;
        if (m->ops) {
            sym_proj_left(m->ops + 8 + j, nx1, moments + j * grid, half, ny1, m->pwork);
            sym_proj_right(m->ops + 14 + j, ny1, half, target, NM, NN, m->pwork);
        } else {
            matmul(m->proj_left + j * NM * nx1, moments + j * grid, half, NM, nx1, ny1);
            matmul(half, m->proj_right + j * ny1 * NN, target, NM, ny1, NN);
        }
        if (j == 0)
            for (long i = 0; i < NM * NN; ++i) bending[i] = projected[i];
        else if (j < 5)
            for (long i = 0; i < NM * NN; ++i) bending[i] = bending[i] + projected[i];
    }
}

/* force and g = topping / E1 at U (PavementModel.internal_force); g may be NULL */
static void internal_force(const pav_model *m, const double *U, double *force, double *g,
                           double *work)
{
    const long mn = m->NM * m->NN;
    double *bending = work, *foundation = work + mn;
    if (m->nonlinear && m->full) nonlinear_full(m, U, bending, foundation, work + 2 * mn);
    for (long i = 0; i < mn; ++i) {
        const double u = U[i];
        double topping = m->k_plate_top[i] * u;
        double f = m->k_linear[i] * u;
        if (m->nonlinear) {
            if (m->full) {
                topping = topping + bending[i];
                f = f + bending[i] + foundation[i];
            } else {
                const double u2 = u * u;
                topping = topping + (m->k2_self[i] + m->k3_self_top[i] * u) * u2;
                f = f + (m->k2_self[i] + m->k3_self[i] * u) * u2;
            }
        }
        if (force) force[i] = f;
        if (g) g[i] = topping / m->E1;
    }
}

/* X_out = X + gain (X + modulus g) for X1, X2 (RK4.step_linear); copy if elastic */
static void internal_variable_step(const pav_model *m, const double *X, const double *g,
                                   double *X_out)
{
    const long mn = m->NM * m->NN;
    for (long k = 0; k < 2; ++k)
        for (long i = 0; i < mn; ++i) {
            const double x = X[k * mn + i];
            X_out[k * mn + i] = m->viscoelastic ? x + m->gain[k] * (x + m->modulus[k] * g[i]) : x;
        }
}

/* q_out, v_out from (q, v, a_prev) and a (QuickDirect.advance) */
static void zhai_advance(const pav_model *m, long n, const double *q, const double *v,
                         const double *a_prev, const double *a, double *q_out, double *v_out)
{
    const long mn = m->NM * m->NN;
    const double h = m->h;
    for (long i = 0; i < mn; ++i) {
        if (n == 0) {
            q_out[i] = q[i] + v[i] * h + m->half_h2 * a[i];
            v_out[i] = v[i] + h * a[i];
        } else {
            q_out[i] = q[i] + v[i] * h + m->cq_now * a[i] - m->cq_prev * a_prev[i];
            v_out[i] = v[i] + m->cv_now * a[i] - m->cv_prev * a_prev[i];
        }
    }
}

/* One internal step. Inputs: the state (U, V, A_prev (NM, NN), X (2, NM, NN)) at step n,
 * the loads F (n_loads,) and the mode shapes at the load points sx (n_loads, NM),
 * sy (n_loads, NN). Outputs (distinct arrays): U_out, V_out, A_out (= the acceleration
 * at step n, the next a_prev), X_out. Returns 0. */
int pav_step(const pav_model *m, long n, const double *U, const double *V,
             const double *A_prev, const double *X, const double *F, const double *sx,
             const double *sy, long n_loads, double *U_out, double *V_out, double *A_out,
             double *X_out)
{
    const long NM = m->NM, NN = m->NN, mn = NM * NN;
    double *load = m->work, *force = load + mn, *g = force + mn, *mid = g + mn;
    double *inner = mid + mn;   /* 2 mn + the full projection's workspace */
    /* modal load: sx'.T @ (F[:, None] * sy') */
    for (long i = 0; i < mn; ++i) load[i] = 0.0;
    for (long l = 0; l < n_loads; ++l) {
        for (long a = 0; a < NM; ++a) {
            double s = sx[l * NM + a];
            if (m->has_patch) s = s * m->patch_x[a];
            for (long b = 0; b < NN; ++b) {
                double t = sy[l * NN + b];
                if (m->has_patch) t = t * m->patch_y[b];
                load[a * NN + b] += s * (F[l] * t);
            }
        }
    }
    internal_force(m, U, force, g, inner);
    for (long i = 0; i < mn; ++i) {
        double rhs = load[i] - m->damping * V[i] - force[i];
        if (m->viscoelastic) rhs = rhs - X[i] - X[mn + i];
        A_out[i] = rhs / m->mass;
    }
    zhai_advance(m, n, U, V, A_prev, A_out, U_out, V_out);
    if (m->midpoint && m->viscoelastic) {
        for (long i = 0; i < mn; ++i) mid[i] = 0.5 * (U[i] + U_out[i]);
        internal_force(m, mid, NULL, g, inner);
    }
    internal_variable_step(m, X, g, X_out);
    return 0;
}
