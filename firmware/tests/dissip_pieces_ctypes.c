/*
 * dissip_pieces_ctypes.c - thin wrappers around the dissipative planner's geometry
 * (firmware/plan/emtraj_plan_dissip_pieces.c, and the members' builders of _ramps.c and
 * _hoist.c) for tests/firmware/test_cplan_dissip_pieces.py, which
 * loads them through ctypes.  Built only into the test library (`make -C firmware/plan
 * pieces-lib`), so that the engine's library carries no test API.
 *
 * The solver is handed around as an opaque buffer of dpt_solver_size() bytes.  Arc sinks are
 * (out, cap): cap 0 means no arcs wanted (a NULL sink, Python's arcs=None).  Every function
 * returns the piece's status (0, or EP_INFEASIBLE) and, for the sinks, -1 when the arcs
 * overflowed the capacity.
 */
#include <math.h>
#include <string.h>

#include "emtraj_plan_dissip.h"

size_t dpt_solver_size(void);
void dpt_init(void *buf, const emtraj_plan_motor_t *m, const emtraj_plan_limits_t *lim, double D,
              double tf);
void dpt_set_a_ref(void *buf, double a_ref);
void dpt_fields(const void *buf, double out[10]);
double dpt_start_guess(void *buf, double ts, double h, double jm, double scale, double a_entry);
size_t dpt_start(const void *buf, double ts, double segs[8], double avp[3]);
double dpt_braked_c(const void *buf, double a_star, double tb);
double dpt_cruise_start(const void *buf, double ts0);
int dpt_ramp_no_coast_guess(const void *buf, double ts, double guess[2]);
int dpt_sigma_at_vlim(const void *buf, double *sigma_v);
int dpt_family(const void *buf, int prefix, const double x[2], int length_kind, double length,
               int suffix, double T2, double sigma2, ep_arc_t *out, size_t cap, size_t *n,
               double res[3], int *nres, double *dmin, double tpva[4], double ref[2]);
int dpt_build(const void *buf, int member, const double params[4], const double *z,
              ep_arc_t *out, size_t cap, size_t *n, double res[3], int *nres, double *dmin);
double dpt_energy(const void *buf, const ep_arc_t *arcs, size_t n);
int dpt_peak_ok(const void *buf, const ep_arc_t *arcs, size_t n);
double dpt_peak_velocity(const void *buf, const ep_arc_t *arcs, size_t n);
double dpt_braking_cost(const void *buf, const ep_arc_t *arcs, size_t n);
double dpt_coast_start(const ep_arc_t *arcs, size_t n);

size_t dpt_solver_size(void)
{
    return sizeof(ep_dsolver_t);
}

void dpt_init(void *buf, const emtraj_plan_motor_t *m, const emtraj_plan_limits_t *lim, double D,
              double tf)
{
    ep_dsolver_init((ep_dsolver_t *)buf, m, lim, D, tf);
}

void dpt_set_a_ref(void *buf, double a_ref)
{
    ((ep_dsolver_t *)buf)->a_ref = a_ref;
}

/* lam, I, F, C, mu, mu2, vlim, alim, jlim, t1 */
void dpt_fields(const void *buf, double out[10])
{
    const ep_dsolver_t *s = (const ep_dsolver_t *)buf;
    out[0] = s->lam;
    out[1] = s->I;
    out[2] = s->F;
    out[3] = s->C;
    out[4] = s->mu;
    out[5] = s->mu2;
    out[6] = s->vlim;
    out[7] = s->alim;
    out[8] = s->jlim;
    out[9] = s->t1;
}

double dpt_start_guess(void *buf, double ts, double h, double jm, double scale, double a_entry)
{
    ep_regen_sol_t sol;
    memset(&sol, 0, sizeof sol);
    sol.ts = ts;
    sol.h = h;
    sol.jm = jm;
    sol.scale = scale;
    sol.a_entry = a_entry;
    return ep_ds_start_guess((ep_dsolver_t *)buf, &sol);
}

/* segs: (kind, duration, jerk, a_jump) x 2 */
size_t dpt_start(const void *buf, double ts, double segs[8], double avp[3])
{
    ep_seg_t s[2];
    size_t n, i;
    ep_ds_start((const ep_dsolver_t *)buf, ts, s, &n, avp);
    for (i = 0; i < n; ++i) {
        segs[4 * i] = (double)s[i].kind;
        segs[4 * i + 1] = s[i].duration;
        segs[4 * i + 2] = s[i].jerk;
        segs[4 * i + 3] = s[i].a_jump;
    }
    return n;
}

double dpt_braked_c(const void *buf, double a_star, double tb)
{
    return ep_ds_braked_c((const ep_dsolver_t *)buf, a_star, tb);
}

double dpt_cruise_start(const void *buf, double ts0)
{
    return ep_ds_cruise_start((const ep_dsolver_t *)buf, ts0);
}

int dpt_ramp_no_coast_guess(const void *buf, double ts, double guess[2])
{
    return ep_ds_ramp_no_coast_guess((const ep_dsolver_t *)buf, ts, guess);
}

int dpt_sigma_at_vlim(const void *buf, double *sigma_v)
{
    return ep_ds_rise_sigma_at_vlim((const ep_dsolver_t *)buf, sigma_v);
}

/* Family.build: prefix(x, length) then suffix(T2, sigma2); tpva the prefix's end state and ref
 * its costate. */
int dpt_family(const void *buf, int prefix, const double x[2], int length_kind, double length,
               int suffix, double T2, double sigma2, ep_arc_t *out, size_t cap, size_t *n,
               double res[3], int *nres, double *dmin, double tpva[4], double ref[2])
{
    const ep_dsolver_t *s = (const ep_dsolver_t *)buf;
    ep_arcs_t sink = {NULL, 0, 0, 0};
    ep_ds_state_t st;
    int rc;
    sink.a = out;
    sink.cap = cap;
    *n = 0;
    *nres = 0;
    memset(&st, 0, sizeof st);
    rc = ep_ds_prefix(s, prefix, x, length_kind, length, cap ? &sink : NULL, &st);
    if (rc)
        return rc;
    tpva[0] = st.t;
    tpva[1] = st.p;
    tpva[2] = st.v;
    tpva[3] = st.a;
    ref[0] = st.ref_v;
    ref[1] = st.ref_j;
    rc = ep_ds_suffix(s, suffix, &st, &T2, sigma2, cap ? &sink : NULL, res, nres);
    *dmin = st.dmin;
    *n = sink.n;
    return rc ? rc : (sink.overflow ? -1 : 0);
}

/* member: 0 ramp, 1 accel-cruise (params[0] = V), 2 rise, 3 driven rise, 4 driven arc rise
 * (params[0] = c), 5 rise/short (params = mode, T2, ride, sigma_v). */
int dpt_build(const void *buf, int member, const double params[4], const double *z,
              ep_arc_t *out, size_t cap, size_t *n, double res[3], int *nres, double *dmin)
{
    const ep_dsolver_t *s = (const ep_dsolver_t *)buf;
    ep_arcs_t sink = {NULL, 0, 0, 0};
    ep_arcs_t *arcs = cap ? &sink : NULL;
    ep_ds_rise_short_t rs;
    int rc;
    sink.a = out;
    sink.cap = cap;
    *n = 0;
    *nres = 0;
    switch (member) {
    case 0:
        rc = ep_ds_build_ramp(s, NULL, z, arcs, res, nres, dmin);
        break;
    case 1:
        rc = ep_ds_build_accel_cruise(s, &params[0], z, arcs, res, nres, dmin);
        break;
    case 2:
        rc = ep_ds_build_rise(s, NULL, z, arcs, res, nres, dmin);
        break;
    case 3:
        rc = ep_ds_build_driven_rise(s, NULL, z, arcs, res, nres, dmin);
        break;
    case 4:
        rc = ep_ds_build_driven_arc_rise(s, &params[0], z, arcs, res, nres, dmin);
        break;
    case 5:
        rs.mode = (int)params[0];
        rs.T2 = params[1];
        rs.ride = params[2];
        rs.sigma_v = params[3];
        rc = ep_ds_build_rise_short(s, &rs, z, arcs, res, nres, dmin);
        break;
    default:
        rc = EP_INFEASIBLE;
    }
    *n = sink.n;
    return rc ? rc : (sink.overflow ? -1 : 0);
}

double dpt_energy(const void *buf, const ep_arc_t *arcs, size_t n)
{
    return ep_ds_energy((const ep_dsolver_t *)buf, arcs, n);
}

int dpt_peak_ok(const void *buf, const ep_arc_t *arcs, size_t n)
{
    return ep_ds_peak_ok((const ep_dsolver_t *)buf, arcs, n);
}

double dpt_peak_velocity(const void *buf, const ep_arc_t *arcs, size_t n)
{
    return ep_ds_peak_velocity((const ep_dsolver_t *)buf, arcs, n);
}

double dpt_braking_cost(const void *buf, const ep_arc_t *arcs, size_t n)
{
    return ep_ds_braking_cost((const ep_dsolver_t *)buf, arcs, n);
}

double dpt_coast_start(const ep_arc_t *arcs, size_t n)
{
    return ep_ds_coast_start(arcs, n);
}
