/*
 * emtraj_plan_hybr.c - the numerics of the dissipative planner's members: Powell's hybrid
 * method for the end conditions (n <= 3 equations) and Powell's direction-set method with
 * bounds for the free lengths (n <= 3 variables).
 *
 * Both reproduce the iterates of the scipy routines that host/emtraj/planners/dissipative calls, so that
 * the C planner and the Python reference visit the same members and follow the same
 * continuation path: ep_hybr those of scipy.optimize.root(method="hybr") (MINPACK's hybrd),
 * ep_powell those of scipy.optimize.minimize(method="Powell", bounds=...).  Every operation
 * is done in the reference's order (no fused multiply-add: the Makefile's -ffp-contract=off),
 * so that on the same function the two evaluate the same points to the last bit (ep_hybr
 * reads back, instead of evaluating again, the points hybrd repeats: see hy_memo_t).
 *
 * Powell's hybrid method (ep_hybr)
 * --------------------------------
 * (Powell 1970; Moré, Garbow and Hillstrom, "User Guide for MINPACK-1", ANL-80-74, 1980,
 * the algorithm of hybrd.)  The iteration keeps x, f(x), and a factored approximate
 * Jacobian J = Q R (Q orthogonal, R upper triangular), with a trust region ||D p|| <= delta
 * in the variables scaled by D:
 *
 *   - J by forward differences, column j from one evaluation at x + h e_j with
 *     h = sqrt(eps) |x_j| (sqrt(eps) = 1.49e-8; h = sqrt(eps) when x_j = 0): scipy's hybr
 *     with its default epsfcn = machine epsilon eps = 2.22e-16; then Householder QR (no
 *     pivoting).
 *   - D: the column norms of the first Jacobian (1 for a zero column), then the largest
 *     column norm met so far at every new Jacobian.  delta starts at 100 ||D x|| (100 when
 *     that is 0) and is lowered to the length of the first step.
 *   - The step: the Gauss-Newton step -R^-1 Q^T f when it is inside the region; else the
 *     point where the dogleg path (from x along the scaled steepest descent to the model's
 *     least value on it, the Cauchy point, then straight to the Gauss-Newton point) leaves
 *     the region, or the steepest descent step of length delta when the Cauchy point is
 *     already outside.  A zero diagonal element of R is replaced by eps times the largest
 *     element of its column.
 *   - The ratio rho of the actual reduction 1 - (||f(x+p)|| / ||f(x)||)^2 to the one the
 *     linear model predicts: rho < 0.1 halves delta; rho >= 0.5 (or a second success in a
 *     row) lets delta grow to 2 ||D p||, and |rho - 1| <= 0.1 sets it there.  The step is
 *     taken when rho >= 1e-4 (f then strictly decreases: x is always the best point).
 *   - After each step, Broyden's rank-1 update of Q and R (Givens rotations), so that most
 *     steps cost one evaluation; a new forward-difference Jacobian when a second step in a
 *     row fails (only then: the new Jacobian does not reset the count of failures, so a
 *     third one goes on with Broyden updates, as in hybrd).  While no step has been taken,
 *     a new Jacobian also restarts D and delta.  When x has not moved since the last
 *     Jacobian (the two failed steps from the first x), the new one is that Jacobian, and
 *     the restarted region's first two steps are the same as before: those points are read
 *     back, not evaluated again, and still counted (so the budget and every iterate are
 *     hybrd's).
 *   - Stops: delta <= xtol ||D x|| or f = 0 (converged, status 0); at least maxfev
 *     evaluations at the end of a step (status 1; the Jacobian's n evaluations may pass the
 *     budget by up to n); no progress (status 2): 0.1 max(0.1 delta, ||D p||) <= eps ||D x||
 *     (xtol too small), five Jacobians in a row without a step that reduced ||f||^2 by 10 %,
 *     or ten steps without one that reduced it by 0.1 %.
 *   - ftol (search.hybr's early exit): every evaluated point -- steps and Jacobian columns
 *     alike -- with |f_i| <= ftol[i] for each i is returned at once (status 0).  The step
 *     test alone would go on for 5-15 evaluations in the rounding around a root.
 * A non-finite residual at a trial point fails the step as it does in scipy, and the
 * Broyden update then carries the NaN into Q R (the next steps are NaN, and fail, until a new
 * Jacobian or the "no progress" exit): the same points as scipy, NaN included.  A non-finite
 * f(x0) stops at once with status 3 (scipy cannot move from such a point either: every step
 * fails, and its result is that f(x0)).
 * With n <= 3 the linear algebra is a few dozen operations on fixed 3 x 3 arrays.
 *
 * Powell's direction-set method with bounds (ep_powell)
 * ----------------------------------------------------
 * (Powell 1964; the variant of scipy's minimize "Powell".)  Each cycle runs a line search
 * along each of the n directions (at first the coordinate axes); each line search is
 * Brent's bounded minimiser (ep_brent_min, scipy's minimize_scalar "bounded") of
 * f(x + alpha d) over the alpha that keep x + alpha d in the box [lo, hi], to xatol = xtol
 * in alpha (the directions are not normalised: the first ones are unit vectors, later ones
 * the displacement of a cycle).  The minimiser never evaluates alpha = 0, so a line search
 * may end higher than it started; the method takes its result anyway, as scipy does.
 * After a cycle from x0 to x: stop when 2 (f0 - f) <= ftol (|f0| + |f|) + 1e-20 (ftol
 * relative), or after maxfev evaluations, or when both are NaN; else evaluate the
 * extrapolated point x + min(1, lmax) (x - x0) (lmax: the box's limit along that line) and,
 * when it is lower and Powell's test
 *     2 (f0 + fe - 2 f) (f0 - f - Delta)^2 < Delta (f0 - fe)^2
 * holds (Delta the largest decrease of one line search of the cycle), search along
 * x - x0 and let its displacement replace the direction of the largest decrease (moved to
 * the end of the set).  The budget is scipy's: an evaluation asked for beyond maxfev ends
 * the search at the last point reached before the line search or extrapolation it belongs to.
 * Every evaluation stays inside the box when x0 is inside it.
 */
#include <float.h>
#include <math.h>
#include <string.h>

#include "emtraj_plan_dissip.h"

#define HY_NMAX 3              /* the largest system */
#define HY_EPS DBL_EPSILON     /* machine epsilon (2.22e-16) */
#define HY_FACTOR 100.0        /* the initial trust region, times ||D x0|| */
#define HY_TRIALS 2            /* the trial points kept per x (hy_memo_t): the two failed ones */
#define HY_ENORM_GIANT 1.3043817825332783e19 /* 2^63.5: the norm's large-component limit */

static double sq(double x)
{
    return x * x;
}

/* The Euclidean norm without overflow or destructive underflow (MINPACK's enorm): the
 * components below 2^-64.5, between, and above 2^63.5 / n are summed separately, each
 * relative to its largest member where it is not the middle range. */
static double hy_norm(int n, const double *v)
{
    const double giant = HY_ENORM_GIANT / (double)n;
    const double dwarf = 0.5 / HY_ENORM_GIANT;
    double big = 0.0, mid = 0.0, small = 0.0; /* the three sums */
    double big_max = 0.0, small_max = 0.0;
    int i;

    /* the usual case, every component in the middle range: the plain sum (the same value) */
    for (i = 0; i < n; ++i) {
        double a = fabs(v[i]);
        if (!(a > dwarf && a < giant))
            break;
        mid += a * a;
    }
    if (i == n)
        return sqrt(mid);
    mid = 0.0;
    for (i = 0; i < n; ++i) {
        double a = fabs(v[i]);
        if (!(a <= dwarf || a >= giant)) {
            mid += a * a; /* (a NaN lands here, and makes the norm NaN) */
        } else if (a > dwarf) {
            if (a > big_max) {
                big = 1.0 + big * sq(big_max / a);
                big_max = a;
            } else {
                big += sq(a / big_max);
            }
        } else if (a > small_max) {
            small = 1.0 + small * sq(small_max / a);
            small_max = a;
        } else if (a != 0.0) {
            small += sq(a / small_max);
        }
    }
    if (big != 0.0)
        return big_max * sqrt(big + (mid / big_max) / big_max);
    if (mid != 0.0) {
        if (mid >= small_max)
            return sqrt(mid * (1.0 + (small_max / mid) * (small_max * small)));
        return sqrt(small_max * ((mid / small_max) + (small_max * small)));
    }
    return small_max * sqrt(small);
}

/* ---- Powell's hybrid method ------------------------------------------------------------- */

typedef struct {
    ep_fnn f;
    void *ctx;
    int n;
    const double *ftol; /* NULL: no early exit */
    int nfev;
    int met;            /* an evaluated point met ftol: it is in (x, fx) */
    double x[HY_NMAX], fx[HY_NMAX];
} hy_eval_t;

/* What the method evaluated at its current x, while x stays there.  Two failed steps in a
 * row ask for a new Jacobian at the same x: its points are the old ones, and before the first
 * step taken (the region restarts with the Jacobian) so are its first two trial points, the
 * failed ones (a new Jacobian at an x that has not moved since its last one is met only
 * there: after it the failures count on from two).  f is a function of the point alone and
 * none of those points met ftol (the method would have stopped), so they are read back, each
 * still counted as an evaluation against the budget: the method runs exactly as if it
 * evaluated them again. */
typedef struct {
    int jac_at_x;              /* jac holds the forward-difference Jacobian at x */
    int again;                 /* the Jacobian was read back: look the trial points up */
    int n_trial;
    double jac[HY_NMAX][HY_NMAX];
    double trial_x[HY_TRIALS][HY_NMAX], trial_f[HY_TRIALS][HY_NMAX];
} hy_memo_t;

/* x has moved: nothing evaluated before is at it. */
static void hy_memo_moved(hy_memo_t *m)
{
    m->jac_at_x = m->again = m->n_trial = 0;
}

/* One evaluation; notes the first point that meets ftol. */
static void hy_call(hy_eval_t *e, const double *x, double *fx)
{
    int i;
    e->f(x, fx, e->ctx);
    e->nfev++;
    if (e->ftol == NULL || e->met)
        return;
    for (i = 0; i < e->n; ++i)
        if (!(fabs(fx[i]) <= e->ftol[i])) /* "not <=": a NaN does not meet it */
            return;
    e->met = 1;
    for (i = 0; i < e->n; ++i) {
        e->x[i] = x[i];
        e->fx[i] = fx[i];
    }
}

/* The dogleg step p (hybrd negates it) for R p = qtb within ||D p|| <= delta. */
static void hy_dogleg(int n, double r[HY_NMAX][HY_NMAX], const double *diag, const double *qtb,
                      double delta, double *p)
{
    double grad[HY_NMAX], tmp[HY_NMAX];
    double qnorm, gnorm, sgnorm, alpha, scale;
    int i, j;

    /* Gauss-Newton: back substitution, a zero pivot replaced by eps times its column's
     * largest element */
    for (j = n - 1; j >= 0; --j) {
        double sum = 0.0, pivot = r[j][j];
        for (i = j + 1; i < n; ++i)
            sum += r[j][i] * p[i];
        if (pivot == 0.0) {
            for (i = 0; i <= j; ++i)
                pivot = fmax(pivot, fabs(r[i][j]));
            pivot *= HY_EPS;
            if (pivot == 0.0)
                pivot = HY_EPS;
        }
        p[j] = (qtb[j] - sum) / pivot;
    }
    for (j = 0; j < n; ++j) {
        grad[j] = 0.0;
        tmp[j] = diag[j] * p[j];
    }
    qnorm = hy_norm(n, tmp);
    if (qnorm <= delta)
        return;

    /* the scaled gradient D^-1 R^T qtb, and the point along it where the model is least */
    for (j = 0; j < n; ++j) {
        for (i = j; i < n; ++i)
            grad[i] += r[j][i] * qtb[j];
        grad[j] /= diag[j];
    }
    gnorm = hy_norm(n, grad);
    sgnorm = 0.0;
    alpha = delta / qnorm;
    if (gnorm != 0.0) {
        for (j = 0; j < n; ++j) {
            grad[j] /= gnorm;
            grad[j] /= diag[j];
        }
        for (j = 0; j < n; ++j) {
            double sum = 0.0;
            for (i = j; i < n; ++i)
                sum += r[j][i] * grad[i];
            tmp[j] = sum;
        }
        scale = hy_norm(n, tmp);
        sgnorm = (gnorm / scale) / scale;
        alpha = 0.0;
        if (sgnorm < delta) {
            /* the Cauchy point is inside: the dogleg's crossing of the boundary */
            double bnorm = hy_norm(n, qtb);
            double t = (bnorm / gnorm) * (bnorm / qnorm) * (sgnorm / delta);
            t = t - (delta / qnorm) * sq(sgnorm / delta) +
                sqrt(sq(t - (delta / qnorm)) +
                     (1.0 - sq(delta / qnorm)) * (1.0 - sq(sgnorm / delta)));
            alpha = ((delta / qnorm) * (1.0 - sq(sgnorm / delta))) / t;
        }
    }
    scale = (1.0 - alpha) * fmin(sgnorm, delta);
    for (j = 0; j < n; ++j)
        p[j] = scale * grad[j] + alpha * p[j];
}

/* A Givens rotation that zeroes b against a: (c, s) and its one-number code tau
 * (|tau| <= 1: s = tau; else c = 1/tau), from which hy_rotations recovers it. */
static void hy_givens(double a, double b, double *c, double *s, double *tau)
{
    if (fabs(a) < fabs(b)) {
        double cot = a / b;
        *s = 0.5 / sqrt(0.25 + 0.25 * (cot * cot));
        *c = *s * cot;
        *tau = 1.0;
        if (fabs(*c) * DBL_MAX > 1.0)
            *tau = 1.0 / *c;
    } else {
        double t = b / a;
        *c = 0.5 / sqrt(0.25 + 0.25 * (t * t));
        *s = *c * t;
        *tau = *s;
    }
}

/* Broyden's update R + v u^T in factored form: on return R is again upper triangular and
 * v[0..n-2], w[0..n-2] code the two sets of rotations that carry Q along (MINPACK's
 * r1updt, with R in place of its lower trapezoidal transpose). */
static void hy_rank1(int n, double r[HY_NMAX][HY_NMAX], const double *u, double *v, double *w)
{
    int i, j;
    double c, s, tau;

    /* rotate v onto its last component, which spreads R's last column into w */
    w[n - 1] = r[n - 1][n - 1];
    for (j = n - 2; j >= 0; --j) {
        w[j] = 0.0;
        if (v[j] != 0.0) {
            hy_givens(v[n - 1], v[j], &c, &s, &tau);
            v[n - 1] = s * v[j] + c * v[n - 1];
            v[j] = tau;
            for (i = j; i < n; ++i) {
                double t = c * r[j][i] - s * w[i];
                w[i] = s * r[j][i] + c * w[i];
                r[j][i] = t;
            }
        }
    }
    /* the rank-1 term, then rotate the spike in w away */
    for (i = 0; i < n; ++i)
        w[i] += v[n - 1] * u[i];
    for (j = 0; j < n - 1; ++j) {
        if (w[j] != 0.0) {
            hy_givens(r[j][j], w[j], &c, &s, &tau);
            for (i = j; i < n; ++i) {
                double t = c * r[j][i] + s * w[i];
                w[i] = -s * r[j][i] + c * w[i];
                r[j][i] = t;
            }
            w[j] = tau;
        }
    }
    r[n - 1][n - 1] = w[n - 1];
}

/* One rotation's (c, s) from its code (hy_givens' tau). */
static void hy_decode(double tau, double *c, double *s)
{
    if (fabs(tau) > 1.0) {
        *c = 1.0 / tau;
        *s = sqrt(1.0 - *c * *c);
    } else {
        *s = tau;
        *c = sqrt(1.0 - *s * *s);
    }
}

/* The rotations coded in v and w (hy_rank1) applied to the columns of Q and of the row
 * vector qtf (MINPACK's r1mpyq; each row is rotated on its own, so row by row is the same). */
static void hy_rotations(int n, double q[HY_NMAX][HY_NMAX], double *qtf, const double *v,
                         const double *w)
{
    double cv[HY_NMAX], sv[HY_NMAX], cw[HY_NMAX], sw[HY_NMAX];
    int i, j;
    for (j = 0; j < n - 1; ++j) {
        hy_decode(v[j], &cv[j], &sv[j]);
        hy_decode(w[j], &cw[j], &sw[j]);
    }
    for (i = 0; i <= n; ++i) {
        double *row = i < n ? q[i] : qtf;
        for (j = n - 2; j >= 0; --j) {
            double t = cv[j] * row[j] - sv[j] * row[n - 1];
            row[n - 1] = sv[j] * row[j] + cv[j] * row[n - 1];
            row[j] = t;
        }
        for (j = 0; j < n - 1; ++j) {
            double t = cw[j] * row[j] + sw[j] * row[n - 1];
            row[n - 1] = -sw[j] * row[j] + cw[j] * row[n - 1];
            row[j] = t;
        }
    }
}

/* Householder QR of the Jacobian in q (no pivoting): R's strict upper triangle is left in q
 * and its diagonal in rdiag, the reflections below; colnorm gets the column norms of J. */
static void hy_qr(int n, double q[HY_NMAX][HY_NMAX], double *rdiag, double *colnorm)
{
    double col[HY_NMAX];
    int i, j, k;

    for (j = 0; j < n; ++j) {
        for (i = 0; i < n; ++i)
            col[i] = q[i][j];
        colnorm[j] = hy_norm(n, col);
    }
    for (j = 0; j < n; ++j) {
        double norm;
        for (i = j; i < n; ++i)
            col[i - j] = q[i][j];
        norm = hy_norm(n - j, col);
        if (norm == 0.0) {
            rdiag[j] = -norm;
            continue;
        }
        if (q[j][j] < 0.0)
            norm = -norm;
        for (i = j; i < n; ++i)
            q[i][j] /= norm;
        q[j][j] += 1.0;
        for (k = j + 1; k < n; ++k) {
            double sum = 0.0, t;
            for (i = j; i < n; ++i)
                sum += q[i][j] * q[i][k];
            t = sum / q[j][j];
            for (i = j; i < n; ++i)
                q[i][k] -= t * q[i][j];
        }
        rdiag[j] = -norm;
    }
}

/* Q^T f from the reflections in q (hy_qr), then Q itself in q (MINPACK's qform). */
static void hy_form_q(int n, double q[HY_NMAX][HY_NMAX], const double *f, double *qtf)
{
    double h[HY_NMAX];
    int i, j, k;

    for (i = 0; i < n; ++i)
        qtf[i] = f[i];
    for (j = 0; j < n; ++j) {
        if (q[j][j] != 0.0) {
            double sum = 0.0, t;
            for (i = j; i < n; ++i)
                sum += q[i][j] * qtf[i];
            t = -sum / q[j][j];
            for (i = j; i < n; ++i)
                qtf[i] += q[i][j] * t;
        }
    }
    for (j = 1; j < n; ++j)
        for (i = 0; i < j; ++i)
            q[i][j] = 0.0;
    for (k = n - 1; k >= 0; --k) {
        for (i = k; i < n; ++i) {
            h[i] = q[i][k];
            q[i][k] = 0.0;
        }
        q[k][k] = 1.0;
        if (h[k] != 0.0) {
            for (j = k; j < n; ++j) {
                double sum = 0.0, t;
                for (i = k; i < n; ++i)
                    sum += q[i][j] * h[i];
                t = sum / h[k];
                for (i = k; i < n; ++i)
                    q[i][j] -= t * h[i];
            }
        }
    }
}

double ep_hybr_fd_step(double xj)
{
    const double h_rel = sqrt(HY_EPS); /* the forward difference's relative step */
    const double h = h_rel * fabs(xj);
    return h == 0.0 ? h_rel : h;
}

/* Everything the hybrid method calls is inlined into each of its copies (EP_FLATTEN), so that
 * a copy for n = 2 or 3 has every loop over n unrolled. */
static int hybr_n(ep_fnn f, void *ctx, const int n, double *x, double xtol, int maxfev,
                             const double *ftol, double *fx)
{
    hy_eval_t ev;
    double fvec[HY_NMAX], fnew[HY_NMAX], xt[HY_NMAX], p[HY_NMAX], tmp[HY_NMAX];
    double diag[HY_NMAX], qtf[HY_NMAX], pred[HY_NMAX], rdiag[HY_NMAX], colnorm[HY_NMAX];
    double q[HY_NMAX][HY_NMAX], r[HY_NMAX][HY_NMAX];
    double fnorm, xnorm = 0.0, delta = 0.0;
    int i, j, iter, ncsuc, ncfail, nslow1, nslow2, status;
    hy_memo_t memo;

    if (n < 1 || n > HY_NMAX || maxfev < 1 || !(xtol >= 0.0))
        return -1;
    ev.f = f;
    ev.ctx = ctx;
    ev.n = n;
    ev.ftol = ftol;
    ev.nfev = 0;
    ev.met = 0;

    hy_memo_moved(&memo);
    hy_call(&ev, x, fvec);
    if (ev.met) {
        status = 0;
        goto done;
    }
    for (i = 0; i < n; ++i)
        if (!isfinite(fvec[i])) {
            status = 3;
            goto done;
        }
    fnorm = hy_norm(n, fvec);
    iter = 1;
    ncsuc = ncfail = nslow1 = nslow2 = 0;
    for (;;) {
        int jeval = 1;

        /* the forward-difference Jacobian, into q */
        if (memo.jac_at_x) {
            for (j = 0; j < n; ++j)
                for (i = 0; i < n; ++i)
                    q[i][j] = memo.jac[i][j];
            ev.nfev += n;
            memo.again = 1;
        } else {
            for (j = 0; j < n; ++j) {
                const double xj = x[j], h = ep_hybr_fd_step(xj);
                x[j] = xj + h;
                hy_call(&ev, x, fnew);
                x[j] = xj;
                if (ev.met) {
                    status = 0;
                    goto done;
                }
                for (i = 0; i < n; ++i)
                    q[i][j] = (fnew[i] - fvec[i]) / h;
            }
            for (j = 0; j < n; ++j)
                for (i = 0; i < n; ++i)
                    memo.jac[i][j] = q[i][j];
            memo.jac_at_x = 1;
        }
        hy_qr(n, q, rdiag, colnorm);
        if (iter == 1) {
            /* no step taken yet: scale by this Jacobian, and (re)start the region */
            for (j = 0; j < n; ++j) {
                diag[j] = colnorm[j] == 0.0 ? 1.0 : colnorm[j];
                tmp[j] = diag[j] * x[j];
            }
            xnorm = hy_norm(n, tmp);
            delta = HY_FACTOR * xnorm == 0.0 ? HY_FACTOR : HY_FACTOR * xnorm;
        }
        for (j = 0; j < n; ++j) {
            for (i = 0; i < j; ++i)
                r[i][j] = q[i][j];
            r[j][j] = rdiag[j];
            for (i = j + 1; i < n; ++i)
                r[i][j] = 0.0;
        }
        hy_form_q(n, q, fvec, qtf);
        for (j = 0; j < n; ++j)
            diag[j] = fmax(diag[j], colnorm[j]);

        for (;;) {
            double pnorm, fnorm1, actred, prered, ratio;
            double u[HY_NMAX], v[HY_NMAX], w[HY_NMAX];

            hy_dogleg(n, r, diag, qtf, delta, p);
            for (j = 0; j < n; ++j) {
                p[j] = -p[j];
                xt[j] = x[j] + p[j];
                tmp[j] = diag[j] * p[j];
            }
            pnorm = hy_norm(n, tmp);
            if (iter == 1)
                delta = fmin(delta, pnorm);
            {
                int k, seen = 0;
                for (k = 0; memo.again && k < memo.n_trial && !seen; ++k)
                    if (memcmp(memo.trial_x[k], xt, (size_t)n * sizeof *xt) == 0) {
                        memcpy(fnew, memo.trial_f[k], (size_t)n * sizeof *fnew);
                        ev.nfev++;
                        seen = 1;
                    }
                if (!seen) {
                    hy_call(&ev, xt, fnew);
                    if (ev.met) {
                        status = 0;
                        goto done;
                    }
                    if (memo.n_trial < HY_TRIALS) {
                        memcpy(memo.trial_x[memo.n_trial], xt, (size_t)n * sizeof *xt);
                        memcpy(memo.trial_f[memo.n_trial], fnew, (size_t)n * sizeof *fnew);
                        memo.n_trial++;
                    }
                }
            }
            fnorm1 = hy_norm(n, fnew);
            actred = fnorm1 < fnorm ? 1.0 - sq(fnorm1 / fnorm) : -1.0;
            for (i = 0; i < n; ++i) {
                double sum = 0.0;
                for (j = i; j < n; ++j)
                    sum += r[i][j] * p[j];
                pred[i] = qtf[i] + sum;
            }
            {
                double t = hy_norm(n, pred);
                prered = t < fnorm ? 1.0 - sq(t / fnorm) : 0.0;
            }
            ratio = prered > 0.0 ? actred / prered : 0.0;

            if (ratio < 0.1) {
                ncsuc = 0;
                ncfail++;
                delta = 0.5 * delta;
            } else {
                ncfail = 0;
                ncsuc++;
                if (ratio >= 0.5 || ncsuc > 1)
                    delta = fmax(delta, pnorm / 0.5);
                if (fabs(ratio - 1.0) <= 0.1)
                    delta = pnorm / 0.5;
            }
            if (ratio >= 1e-4) {
                hy_memo_moved(&memo);
                for (j = 0; j < n; ++j) {
                    x[j] = xt[j];
                    tmp[j] = diag[j] * x[j];
                    fvec[j] = fnew[j];
                }
                xnorm = hy_norm(n, tmp);
                fnorm = fnorm1;
                iter++;
            }
            nslow1++;
            if (actred >= 0.001)
                nslow1 = 0;
            if (jeval)
                nslow2++;
            if (actred >= 0.1)
                nslow2 = 0;

            if (delta <= xtol * xnorm || fnorm == 0.0) {
                status = 0;
                goto done;
            }
            status = -1;
            if (ev.nfev >= maxfev)
                status = 1;
            /* no progress overrides the budget, as hybrd's later tests override its info */
            if (0.1 * fmax(0.1 * delta, pnorm) <= HY_EPS * xnorm || nslow2 == 5 || nslow1 == 10)
                status = 2;
            if (status >= 0)
                goto done;
            if (ncfail == 2)
                break; /* a new Jacobian */

            /* Broyden: J += (f(x+p) - f(x) - J p) (D^2 p)^T / ||D p||^2, in Q R form */
            for (j = 0; j < n; ++j) {
                double sum = 0.0;
                for (i = 0; i < n; ++i)
                    sum += q[i][j] * fnew[i];
                v[j] = (sum - pred[j]) / pnorm;
                u[j] = diag[j] * ((diag[j] * p[j]) / pnorm);
                if (ratio >= 1e-4)
                    qtf[j] = sum;
            }
            hy_rank1(n, r, u, v, w);
            hy_rotations(n, q, qtf, v, w);
            jeval = 0;
        }
    }

done:
    if (ev.met) {
        for (i = 0; i < n; ++i) {
            x[i] = ev.x[i];
            fvec[i] = ev.fx[i];
        }
    }
    if (fx)
        for (i = 0; i < n; ++i)
            fx[i] = fvec[i];
    return status;
}

/* ep_hybr: a copy of the method for each system size of the planner's members (n = 2, 3; the
 * constant n lets the compiler unroll the linear algebra), the general one for n = 1. */
static EP_FLATTEN int hybr_2(ep_fnn f, void *ctx, double *x, double xtol, int maxfev,
                             const double *ftol, double *fx)
{
    return hybr_n(f, ctx, 2, x, xtol, maxfev, ftol, fx);
}

static EP_FLATTEN int hybr_3(ep_fnn f, void *ctx, double *x, double xtol, int maxfev,
                             const double *ftol, double *fx)
{
    return hybr_n(f, ctx, 3, x, xtol, maxfev, ftol, fx);
}

int ep_hybr(ep_fnn f, void *ctx, int n, double *x, double xtol, int maxfev, const double *ftol,
            double *fx)
{
    if (n == 2)
        return hybr_2(f, ctx, x, xtol, maxfev, ftol, fx);
    if (n == 3)
        return hybr_3(f, ctx, x, xtol, maxfev, ftol, fx);
    return hybr_n(f, ctx, n, x, xtol, maxfev, ftol, fx);
}

/* ---- Powell's direction-set method with bounds ------------------------------------------ */

typedef struct {
    ep_fnv f;
    void *ctx;
    int n;
    int nfev, maxfev;
    int aborted;         /* an evaluation beyond maxfev was asked for */
    const double *p, *d; /* the current line p + alpha d */
} pw_state_t;

static double pw_eval(pw_state_t *s, const double *x)
{
    if (s->nfev >= s->maxfev) {
        s->aborted = 1;
        return (double)INFINITY; /* not evaluated: the search is over */
    }
    s->nfev++;
    return s->f(x, s->ctx);
}

static double pw_along(double alpha, void *ctx)
{
    pw_state_t *s = ctx;
    double x[HY_NMAX];
    int i;
    for (i = 0; i < s->n; ++i)
        x[i] = s->p[i] + alpha * s->d[i];
    return pw_eval(s, x);
}

/* The range of alpha that keeps x + alpha d in [lo, hi] (over d's nonzero components; (0, 0)
 * when empty: scipy's _line_for_search).  Returns 0 when d is zero. */
static int pw_line_range(int n, const double *x, const double *d, const double *lo,
                         const double *hi, double *amin, double *amax)
{
    int i, any = 0;
    for (i = 0; i < n; ++i) {
        double low, high, cmin, cmax;
        if (d[i] == 0.0)
            continue;
        low = (lo[i] - x[i]) / d[i];
        high = (hi[i] - x[i]) / d[i];
        /* + 0.0 as numpy's sum with the masked zero (a -0 becomes +0) */
        cmin = d[i] > 0.0 ? low + 0.0 : 0.0 + high;
        cmax = d[i] > 0.0 ? high + 0.0 : 0.0 + low;
        if (!any || cmin > *amin)
            *amin = cmin;
        if (!any || cmax < *amax)
            *amax = cmax;
        any = 1;
    }
    if (!any)
        return 0;
    if (!(*amax >= *amin))
        *amin = *amax = 0.0;
    return 1;
}

/* Brent's bounded search along d from x (f(x) = *fval): x, *fval and d (then the
 * displacement) updated; -1 when the budget ran out (nothing changed). */
static int pw_line_search(pw_state_t *s, double *x, double *d, double *fval, const double *lo,
                          const double *hi, double xatol)
{
    double p[HY_NMAX], amin = 0.0, amax = 0.0, alpha, fmin_line;
    int i, maxiter = 500; /* minimize_scalar's default */

    if (!pw_line_range(s->n, x, d, lo, hi, &amin, &amax))
        return 0; /* no direction: nothing to search */
    /* one evaluation more than the budget holds is the one that aborts */
    if (s->maxfev - s->nfev + 1 < maxiter)
        maxiter = s->maxfev - s->nfev + 1;
    for (i = 0; i < s->n; ++i)
        p[i] = x[i];
    s->p = p;
    s->d = d;
    alpha = ep_brent_min(pw_along, s, amin, amax, xatol, maxiter, &fmin_line);
    if (s->aborted)
        return -1;
    for (i = 0; i < s->n; ++i) {
        d[i] = alpha * d[i];
        x[i] = p[i] + d[i];
    }
    *fval = fmin_line;
    return 0;
}

double ep_powell(ep_fnv f, void *ctx, int n, double *x, const double *lo, const double *hi,
                 double xtol, double ftol, int maxfev)
{
    pw_state_t s;
    double direc[HY_NMAX][HY_NMAX], d[HY_NMAX], x1[HY_NMAX], x2[HY_NMAX];
    double fval, xatol;
    long iter = 0, maxiter = -1; /* -1: no cycle limit */
    int i, j;

    if (n < 1 || n > HY_NMAX)
        return (double)NAN;
    for (i = 0; i < n; ++i)
        if (!isfinite(lo[i]) || !isfinite(hi[i]))
            return (double)NAN;
    if (maxfev < 1) { /* scipy's default when neither budget is given */
        maxfev = 1000 * n;
        maxiter = 1000 * n;
    }
    /* scipy hands the line search tol = 100 xtol, which divides it by 100 again */
    xatol = (xtol * 100.0) / 100.0;
    s.f = f;
    s.ctx = ctx;
    s.n = n;
    s.nfev = 0;
    s.maxfev = maxfev;
    s.aborted = 0;

    for (i = 0; i < n; ++i)
        for (j = 0; j < n; ++j)
            direc[i][j] = i == j ? 1.0 : 0.0;
    fval = pw_eval(&s, x);
    for (i = 0; i < n; ++i)
        x1[i] = x[i];
    for (;;) {
        double fx = fval, fx2, delta = 0.0, amin = 0.0, amax = 1.0, step;
        int bigind = 0, moved;

        for (i = 0; i < n; ++i) {
            double before = fval;
            for (j = 0; j < n; ++j)
                d[j] = direc[i][j];
            if (pw_line_search(&s, x, d, &fval, lo, hi, xatol) < 0)
                return fval;
            if (before - fval > delta) {
                delta = before - fval;
                bigind = i;
            }
        }
        iter++;
        if (2.0 * (fx - fval) <= ftol * (fabs(fx) + fabs(fval)) + 1e-20)
            break;
        if (s.nfev >= s.maxfev || (maxiter > 0 && iter >= maxiter))
            break;
        if (isnan(fx) && isnan(fval))
            break;

        /* the extrapolated point x + (x - x1), cut at the box */
        for (j = 0; j < n; ++j) {
            d[j] = x[j] - x1[j];
            x1[j] = x[j];
        }
        if (!pw_line_range(n, x, d, lo, hi, &amin, &amax))
            amax = 1.0; /* the cycle did not move: x itself */
        step = 1.0 < amax ? 1.0 : amax;
        for (j = 0; j < n; ++j)
            x2[j] = x[j] + step * d[j];
        fx2 = pw_eval(&s, x2);
        if (s.aborted)
            break;
        if (fx > fx2) {
            double t = 2.0 * (fx + fx2 - 2.0 * fval), tt = fx - fval - delta;
            t *= tt * tt;
            tt = fx - fx2;
            t -= delta * tt * tt;
            if (t < 0.0) {
                if (pw_line_search(&s, x, d, &fval, lo, hi, xatol) < 0)
                    break;
                moved = 0;
                for (j = 0; j < n; ++j)
                    moved |= d[j] != 0.0;
                if (moved) {
                    for (j = 0; j < n; ++j) {
                        direc[bigind][j] = direc[n - 1][j];
                        direc[n - 1][j] = d[j];
                    }
                }
            }
        }
    }
    return fval;
}
