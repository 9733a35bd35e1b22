/* The fused monolithic step: vehicles and pavement coupled in one call per block of steps.
 *
 * It restates MonolithicSolver.evaluate + advance (orchestrator/cosim/monolithic.py) with
 * the same C functions as the units of a co-simulation under VRCOSIM_KERNEL=c, in the
 * same order, so that jacobi at h = dt through the FMUs equals it bit for bit:
 *
 *   x, y, vx    per vehicle                      veh_contact      (VehicleUnit outputs)
 *   off plate?                                   pav_first_off_plate (PavementUnit)
 *   shapes      at (x, y)                        pav_shapes       (PavementUnit.shapes)
 *   w, w_dot    under the tires                  pav_deflection   (PavementUnit outputs)
 *   a_v, F      per vehicle                      veh_forces       (VehicleUnit step/outputs)
 *   U, V, A, X  one pavement step                pav_step         (PavementUnit step)
 *   Z, Zv, Za   one quick-direct step per vehicle veh_advance     (VehicleUnit step)
 *
 * Nothing here allocates; the workspace is the model's.
 */
#include <stddef.h>
#include <string.h>

#include "coupled_kernel.h"

int cpl_kernel_version(void) { return CPL_KERNEL_VERSION; }

long cpl_row_size(const cpl_model *m)
{
    long size = 0;
    for (long k = 0; k < m->n_vehicles; ++k) {
        const long nw = m->vehicles[k]->n_wheels;
        size += 4 * nw + 3 + nw + 1 + nw;
    }
    return size + 4 * m->n_loads + 2;
}

long cpl_evaluate(const cpl_model *m, long n, const double *Z, const double *Zv,
                  const double *U, const double *V)
{
    const double t = n * m->h;
    const long nl = m->n_loads;
    for (long k = 0; k < m->n_vehicles; ++k) {
        const long o = m->load_offset[k];
        veh_contact(m->vehicles[k], t, m->x + o, m->y + o, m->vx + o);
    }
    const long off = pav_first_off_plate(m->out, nl, m->x, m->y);
    if (off >= 0) return off;
    pav_shapes(m->out, nl, m->x, m->y, m->sx, m->dsx, m->sy, m->cy);
    pav_deflection(m->out, nl, U, V, m->sx, m->dsx, m->sy, m->vx, m->w, m->w_dot);
    for (long k = 0; k < m->n_vehicles; ++k) {
        const long o = m->load_offset[k], d = m->dof_offset[k];
        veh_forces(m->vehicles[k], m->x + o, m->vx + o, Z + d, Zv + d, m->w + o,
                   m->w_dot + o, m->a + d, m->F + o);
    }
    return -1;
}

void cpl_advance(const cpl_model *m, long n, double *Z, double *Zv, double *Za, double *U,
                    double *V, double *A, double *X)
{
    const long mn = m->pav->NM * m->pav->NN;
    double *U1 = m->scratch, *V1 = U1 + mn, *A1 = V1 + mn, *X1 = A1 + mn, *Z1 = X1 + 2 * mn;
    pav_step(m->pav, n, U, V, A, X, m->F, m->sx, m->sy, m->n_loads, U1, V1, A1, X1);
    memcpy(U, U1, 5 * mn * sizeof(double));   /* U1, V1, A1, X1 are contiguous */
    (void)V1;
    for (long k = 0; k < m->n_vehicles; ++k) {
        const long d = m->dof_offset[k];
        veh_advance(m->vehicles[k], n, Z + d, Zv + d, Za + d, m->a + d, Z1 + d, Zv + d);
    }
    /* veh_advance reads Zv[i] before it writes it, element by element; Z needs a copy */
    memcpy(Z, Z1, m->n_dof * sizeof(double));
    memcpy(Za, m->a, m->n_dof * sizeof(double));
}

long cpl_steps(const cpl_model *m, long k, long n, double *Z, double *Zv, double *Za,
               double *U, double *V, double *A, double *X, double *row, long *done,
               long evaluated)
{
    long off = -1, j = 0;
    for (; j < k; ++j) {
        /* the state n is evaluated already: the workspace holds what cpl_evaluate would
         * write again (it is a function of the state alone) */
        if (!(evaluated && j == 0)) {
            off = cpl_evaluate(m, n + j, Z, Zv, U, V);
            if (off >= 0) break;
        }
        cpl_advance(m, n + j, Z, Zv, Za, U, V, A, X);
    }
    if (off < 0 && !(evaluated && k == 0)) off = cpl_evaluate(m, n + j, Z, Zv, U, V);
    if (done) *done = j;
    if (off < 0 && row) cpl_row(m, Z, U, V, row);
    return off;
}

void cpl_row(const cpl_model *m, const double *Z, const double *U, const double *V,
             double *row)
{
    const long nl = m->n_loads;
    double *p = row;
    for (long k = 0; k < m->n_vehicles; ++k) {
        const veh_model *v = m->vehicles[k];
        const long nw = v->n_wheels, o = m->load_offset[k], d = m->dof_offset[k];
        memcpy(p, m->F + o, nw * sizeof(double)); p += nw;
        memcpy(p, m->x + o, nw * sizeof(double)); p += nw;
        memcpy(p, m->y + o, nw * sizeof(double)); p += nw;
        memcpy(p, m->vx + o, nw * sizeof(double)); p += nw;
        memcpy(p, Z + d, (3 + nw) * sizeof(double)); p += 3 + nw;
        *p++ = m->a[d];
        veh_roughness(v, m->x + o, p, NULL); p += nw;
    }
    memcpy(p, m->w, nl * sizeof(double)); p += nl;
    memcpy(p, m->w_dot, nl * sizeof(double)); p += nl;
    pav_deflection(m->out, 1, U, V, m->probe_sx, m->probe_dsx, m->probe_sy, m->zero, p, p + 1);
    p += 2;
    pav_strains(m->out, nl, U, m->sx, m->dsx, m->sy, m->cy, p, p + nl);
}
