/*
 * Fatrop's OCP C interface (fatrop/ocp/OCPCInterface.h, shipped in the CasADi wheel) fed from
 * per-node blocks that cueing/washout/fatrop_ocp.py fills: this file only hands Fatrop the
 * dimensions, the bounds, the start point and the blocks, and forwards the whole-horizon
 * evaluations to the Python callbacks. Compiled once per machine and CasADi version.
 *
 * Node k (0 <= k < K) holds the inputs u_k (nu[k]) and the states x_k (nx[k]); every block is
 * column major with nu[k] + nx[k] + 1 rows ordered (u_k, x_k, then one row of values):
 *   BAbt     (nu + nx + 1) x nx[k+1]  [B^T; A^T; b^T] of x_{k+1} = F(u_k, x_k) linearised
 *   RSQrqt   (nu + nx + 1) x (nu + nx) the Lagrangian's Hessian, then its gradient
 *   Ggt      (nu + nx + 1) x ng[k]      the equality rows' Jacobian (transposed), then residuals
 *   Ggt_ineq (nu + nx + 1) x ng_ineq[k] the same for the inequality rows, then their values
 */
#include <stddef.h>
#include <string.h>

#include <blasfeo.h>
#include <fatrop/ocp/OCPCInterface.h>

typedef int (*cueing_jac_cb)(const double *primal);
typedef int (*cueing_cv_cb)(const double *primal, double *res);
typedef int (*cueing_grad_cb)(double scale, const double *primal, double *res);
typedef int (*cueing_obj_cb)(double scale, const double *primal, double *res);
typedef int (*cueing_hess_cb)(double scale, const double *primal, const double *lam);

/* Filled by Python (ctypes); every array is owned by Python and outlives the solver. */
struct cueing_ocp {
    int K;
    const int *nx, *nu, *ng, *ng_ineq;
    const double *BAbt, *RSQrqt, *Ggt, *Ggt_ineq;
    const long *BAbt_offs, *RSQrqt_offs, *Ggt_offs, *Ggt_ineq_offs;
    const double *lower, *upper;
    const long *bounds_offs;
    const double *x_init, *u_init;
    const long *x_offs, *u_offs;
    cueing_jac_cb jac;
    cueing_cv_cb cv;
    cueing_grad_cb grad;
    cueing_obj_cb obj;
    cueing_hess_cb hess;
    struct FatropOcpCInterface interface;
};

#define OCP(user) ((const struct cueing_ocp *) (user))

static fatrop_int get_nx(fatrop_int k, void *user) {
    const struct cueing_ocp *p = OCP(user);
    return p->nx[k < p->K ? k : p->K - 1];
}

static fatrop_int get_nu(fatrop_int k, void *user) { return k < OCP(user)->K ? OCP(user)->nu[k] : 0; }
static fatrop_int get_ng(fatrop_int k, void *user) { return OCP(user)->ng[k]; }
static fatrop_int get_ng_ineq(fatrop_int k, void *user) { return OCP(user)->ng_ineq[k]; }
static fatrop_int get_horizon_length(void *user) { return OCP(user)->K; }

static fatrop_int get_bounds(double *lower, double *upper, fatrop_int k, void *user) {
    const struct cueing_ocp *p = OCP(user);
    memcpy(lower, p->lower + p->bounds_offs[k], sizeof(double) * p->ng_ineq[k]);
    memcpy(upper, p->upper + p->bounds_offs[k], sizeof(double) * p->ng_ineq[k]);
    return 0;
}

static fatrop_int get_initial_xk(double *xk, fatrop_int k, void *user) {
    const struct cueing_ocp *p = OCP(user);
    memcpy(xk, p->x_init + p->x_offs[k], sizeof(double) * p->nx[k]);
    return 0;
}

static fatrop_int get_initial_uk(double *uk, fatrop_int k, void *user) {
    const struct cueing_ocp *p = OCP(user);
    memcpy(uk, p->u_init + p->u_offs[k], sizeof(double) * p->nu[k]);
    return 0;
}

/* The per-node blocks: copied from what the last whole-horizon evaluation filled. */
static void pack(int rows, int cols, const double *block, struct blasfeo_dmat *res) {
    if (rows > 0 && cols > 0) blasfeo_pack_dmat(rows, cols, (double *) block, rows, res, 0, 0);
}

static fatrop_int eval_BAbt(const double *x_next, const double *u, const double *x, const double *stage_params,
                            const double *global_params, struct blasfeo_dmat *res, fatrop_int k, void *user) {
    const struct cueing_ocp *p = OCP(user);
    pack(p->nu[k] + p->nx[k] + 1, p->nx[k + 1], p->BAbt + p->BAbt_offs[k], res);
    return 0;
}

static fatrop_int eval_RSQrqt(const double *objective_scale, const double *u, const double *x, const double *lam_dyn,
                              const double *lam_eq, const double *lam_ineq, const double *stage_params,
                              const double *global_params, struct blasfeo_dmat *res, fatrop_int k, void *user) {
    const struct cueing_ocp *p = OCP(user);
    pack(p->nu[k] + p->nx[k] + 1, p->nu[k] + p->nx[k], p->RSQrqt + p->RSQrqt_offs[k], res);
    return 0;
}

static fatrop_int eval_Ggt(const double *u, const double *x, const double *stage_params, const double *global_params,
                           struct blasfeo_dmat *res, fatrop_int k, void *user) {
    const struct cueing_ocp *p = OCP(user);
    pack(p->nu[k] + p->nx[k] + 1, p->ng[k], p->Ggt + p->Ggt_offs[k], res);
    return 0;
}

static fatrop_int eval_Ggt_ineq(const double *u, const double *x, const double *stage_params,
                                const double *global_params, struct blasfeo_dmat *res, fatrop_int k, void *user) {
    const struct cueing_ocp *p = OCP(user);
    pack(p->nu[k] + p->nx[k] + 1, p->ng_ineq[k], p->Ggt_ineq + p->Ggt_ineq_offs[k], res);
    return 0;
}

/* Whole-horizon evaluations. Returning 1 tells Fatrop the result is complete (no per-node
 * calls); the Jacobian and the Hessian return 0: Fatrop then asks for each node's blocks. */
static fatrop_int full_jac(const double *primal, const double *stage_params, const double *global_params,
                           struct blasfeo_dmat *BAbt, struct blasfeo_dmat *Ggt, struct blasfeo_dmat *Ggt_ineq,
                           const struct FatropOcpCDims *dims, void *user) {
    OCP(user)->jac(primal);
    return 0;
}

static fatrop_int full_cv(const double *primal, const double *stage_params, const double *global_params, double *res,
                          const struct FatropOcpCDims *dims, void *user) {
    OCP(user)->cv(primal, res);
    return 1;
}

static fatrop_int full_grad(double scale, const double *primal, const double *stage_params,
                            const double *global_params, double *res, const struct FatropOcpCDims *dims, void *user) {
    OCP(user)->grad(scale, primal, res);
    return 1;
}

static fatrop_int full_obj(double scale, const double *primal, const double *stage_params,
                           const double *global_params, double *res, const struct FatropOcpCDims *dims, void *user) {
    OCP(user)->obj(scale, primal, res);
    return 1;
}

static fatrop_int full_hess(double scale, const double *primal, const double *lam, const double *stage_params,
                            const double *global_params, struct blasfeo_dmat *res, const struct FatropOcpCDims *dims,
                            void *user) {
    OCP(user)->hess(scale, primal, lam);
    return 0;
}

/* sizeof(struct cueing_ocp): Python's mirror of the struct must not be smaller. */
size_t cueing_fatrop_ocp_size(void) { return sizeof(struct cueing_ocp); }

/* Fatrop's solver for the problem in *p (prints to stdout; free with fatrop_ocp_c_destroy). */
struct FatropOcpCSolver *cueing_fatrop_create(struct cueing_ocp *p) {
    struct FatropOcpCInterface *f = &p->interface;
    memset(f, 0, sizeof(*f));
    f->get_nx = get_nx;
    f->get_nu = get_nu;
    f->get_ng = get_ng;
    f->get_ng_ineq = get_ng_ineq;
    f->get_horizon_length = get_horizon_length;
    f->get_bounds = get_bounds;
    f->get_initial_xk = get_initial_xk;
    f->get_initial_uk = get_initial_uk;
    f->eval_BAbt = eval_BAbt;
    f->eval_RSQrqt = eval_RSQrqt;
    f->eval_Ggt = eval_Ggt;
    f->eval_Ggt_ineq = eval_Ggt_ineq;
    f->full_eval_constr_jac = full_jac;
    f->full_eval_contr_viol = full_cv;
    f->full_eval_obj_grad = full_grad;
    f->full_eval_obj = full_obj;
    f->full_eval_lag_hess = full_hess;
    f->user_data = p;
    return fatrop_ocp_c_create(f, 0, 0);
}

/* The solver's primal and dual vectors (blasfeo_dvec's data) and its offsets into them:
 * out[k], out[K + k], out[2K + k], out[3K + k] = ux_offs, g_offs, g_ineq_offs, dyn_eq_offs
 * (the last K - 1 of them). */
const double *cueing_fatrop_primal(struct FatropOcpCSolver *s) { return fatrop_ocp_c_get_primal(s)->pa; }
const double *cueing_fatrop_dual(struct FatropOcpCSolver *s) { return fatrop_ocp_c_get_dual(s)->pa; }

void cueing_fatrop_offsets(struct FatropOcpCSolver *s, int *out) {
    const struct FatropOcpCDims *d = fatrop_ocp_c_get_dims(s);
    int K = d->K, k;
    for (k = 0; k < K; ++k) {
        out[k] = d->ux_offs[k];
        out[K + k] = d->g_offs[k];
        out[2 * K + k] = d->g_ineq_offs[k];
        out[3 * K + k] = k < K - 1 ? d->dyn_eq_offs[k] : -1;
    }
}

/* The solver's statistics: the 9 times [s], then the 8 counts and flags, as doubles. */
void cueing_fatrop_stats(struct FatropOcpCSolver *s, double *out) {
    const struct FatropOcpCStats *t = fatrop_ocp_c_get_stats(s);
    double v[16] = {t->compute_sd_time, t->duinf_time, t->eval_hess_time, t->eval_jac_time, t->eval_cv_time,
                    t->eval_grad_time, t->eval_obj_time, t->initialization_time, t->time_total,
                    t->eval_hess_count, t->eval_jac_count, t->eval_cv_count, t->eval_grad_count,
                    t->eval_obj_count, t->iterations_count, t->return_flag};
    memcpy(out, v, sizeof(v));
}
