/*
 * test_support.h - a tiny test trajectory of the tests' own (not the
 * generated one): the septic rest-to-rest polynomial
 *   s(u) = 35 u^4 - 84 u^5 + 70 u^6 - 20 u^7,  u = t / tf,
 * which has zero velocity, acceleration and jerk at both ends, and the lab
 * flywheel's model (Table 3, kt = 5.18e-2: docs/errata.md).
 */
#ifndef EMTRAJ_TEST_SUPPORT_H
#define EMTRAJ_TEST_SUPPORT_H

#include <math.h>

#include "emtraj_ctrl.h"
#include "emtraj_plant.h"

/* include after <cmocka.h>: |a - b| <= tol, with the values on failure */
#define assert_close(a, b, tol) assert_close_((double)(a), (double)(b), (double)(tol), #a, __FILE__, __LINE__)
static inline void assert_close_(double a, double b, double tol, const char *what, const char *file, int line)
{
    if (!(fabs(a - b) <= tol)) {
        print_error("%s = %.17g, expected %.17g +- %.3g\n", what, a, b, tol);
        _fail(file, line);
    }
}

typedef struct {
    double start, distance, tf;
} poly_traj_t;

static inline void poly_eval(const poly_traj_t *p, double t, double out[4])
{
    double u, s, ds, dds, ddds;
    if (t <= 0.0 || t >= p->tf) {
        out[0] = p->start + (t <= 0.0 ? 0.0 : p->distance);
        out[1] = out[2] = out[3] = 0.0;
        return;
    }
    u = t / p->tf;
    s = u * u * u * u * (35.0 + u * (-84.0 + u * (70.0 - 20.0 * u)));
    ds = u * u * u * (140.0 + u * (-420.0 + u * (420.0 - 140.0 * u)));
    dds = u * u * (420.0 + u * (-1680.0 + u * (2100.0 - 840.0 * u)));
    ddds = u * (840.0 + u * (-5040.0 + u * (8400.0 - 4200.0 * u)));
    out[0] = p->start + p->distance * s;
    out[1] = p->distance * ds / p->tf;
    out[2] = p->distance * dds / (p->tf * p->tf);
    out[3] = p->distance * ddds / (p->tf * p->tf * p->tf);
}

static inline void poly_ref(void *ctx, emtraj_real t, emtraj_ref_t *r)
{
    double o[4];
    poly_eval((const poly_traj_t *)ctx, (double)t, o);
    r->pos = (emtraj_real)o[0];
    r->vel = (emtraj_real)o[1];
    r->acc = (emtraj_real)o[2];
    r->jerk = (emtraj_real)o[3];
}

#define LAB_I 2.08e-6
#define LAB_F 3.37e-7
#define LAB_C 7.03e-5
#define LAB_RA 53.9
#define LAB_KT 5.18e-2

static inline void lab_ctrl_config(emtraj_ctrl_config_t *c)
{
    emtraj_ctrl_default_config(c);
    c->inertia = (emtraj_real)LAB_I;
    c->viscous_friction = (emtraj_real)LAB_F;
    c->constant_torque = (emtraj_real)LAB_C;
    c->gravity_torque = EMTRAJ_R(0.0);
    c->resistance = (emtraj_real)LAB_RA;
    c->torque_constant = (emtraj_real)LAB_KT;
    c->drive_gain = EMTRAJ_R(2.4);
    c->max_encoder_step = EMTRAJ_R(0.7);
}

static inline void lab_plant_params(emtraj_plant_params_t *p, double inductance, double dt)
{
    p->inertia = LAB_I;
    p->viscous_friction = LAB_F;
    p->coulomb_torque = LAB_C;
    p->gravity_torque = 0.0;
    p->resistance = LAB_RA;
    p->torque_constant = LAB_KT;
    p->inductance = inductance;
    p->drive_gain = 2.4;
    p->supply_voltage = 24.0;
    p->reference_lsb = 0.0;
    p->counts_per_rev = 4096u;
    p->voltage_noise = 0.0;
    p->current_noise = 0.0;
    p->dt = dt;
}

#endif /* EMTRAJ_TEST_SUPPORT_H */
