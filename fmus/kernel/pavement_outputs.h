/* The pavement's per-step outputs in C (pavement_outputs.c): mode shapes at points, the
 * deflection and its rate along the path, the principal strains at the bottoms of both
 * layers, and the on-plate check. They restate fmus/pavement/model.py (PavementModel.
 * shapes_at, deflection, curvatures + strains, first_off_plate) term by term; used by the
 * pavement unit (fmus/pavement/unit.py via fmus/kernel/pavement_outputs.py) and by the
 * fused monolithic step, so both do the same float operations. The struct's field order
 * is mirrored by fmus/kernel/pavement_outputs.py:_OutModel. */
#ifndef VRCOSIM_PAVEMENT_OUTPUTS_H
#define VRCOSIM_PAVEMENT_OUTPUTS_H

typedef struct {
    long NM, NN;                 /* modes along x and y */
    const double *alpha, *gamma; /* (NM,), (NN,): m pi / L, n pi / B, 1/m */
    double L, B;                 /* plate length and width, m */
    double z_bottom[2];          /* bottoms of the topping and of the base course, m, z up
                                    from the neutral layer (PavementModel.z_bottoms) */
    /* more fields after, if needed */
} pav_out_model;

/* Mode-shape factors at n points (x, y), m: sx (n, NM) = sin(alpha x), dsx (n, NM) =
 * alpha cos(alpha x), sy (n, NN) = sin(gamma y), cy (n, NN) = gamma cos(gamma y). */
void pav_shapes(const pav_out_model *m, long n, const double *x, const double *y, double *sx,
                double *dsx, double *sy, double *cy);

/* PavementModel.deflection: w (n,) = sum_mn U_mn sx_m sy_n (m) and w_dot (n,) =
 * sum_mn U_dot_mn sx_m sy_n + vx sum_mn U_mn dsx_m sy_n (m/s). U, U_dot C-ordered (NM, NN). */
void pav_deflection(const pav_out_model *m, long n, const double *U, const double *U_dot,
                    const double *sx, const double *dsx, const double *sy, const double *vx,
                    double *w, double *w_dot);

/* PavementModel.strains(PavementModel.curvatures(U, shapes, y)): the largest principal
 * strains (tension positive) at z_bottom[0] (eps1) and z_bottom[1] (eps2), each (n,). */
void pav_strains(const pav_out_model *m, long n, const double *U, const double *sx,
                 const double *dsx, const double *sy, const double *cy, double *eps1,
                 double *eps2);

/* Index of the first point off the plate [0, L] x [0, B] (NaN counts as off), -1 if all
 * are on it (PavementModel.first_off_plate). */
long pav_first_off_plate(const pav_out_model *m, long n, const double *x, const double *y);

/* The same outputs for a set of n points bound once (the pavement unit's loads or probe):
 * fewer arguments per call, which is most of the cost from Python (ctypes converts each).
 * x, y, vx (n,) are the points' inputs; sx, dsx, sy, cy their shapes (filled by
 * pav_points_shapes); out (2, n) receives w, w_dot or eps1, eps2. */
typedef struct {
    const pav_out_model *m;
    long n;
    const double *x, *y, *vx;
    double *sx, *dsx, *sy, *cy;
    double *out;
} pav_out_points;

/* pav_shapes at p->x, p->y into p->sx, dsx, sy, cy */
void pav_points_shapes(const pav_out_points *p);
/* pav_deflection with p's shapes and speeds into p->out (w, w_dot) */
void pav_points_deflection(const pav_out_points *p, const double *U, const double *U_dot);
/* pav_strains with p's shapes into p->out (eps1, eps2) */
void pav_points_strains(const pav_out_points *p, const double *U);

#endif
