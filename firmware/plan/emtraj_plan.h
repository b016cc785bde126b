/*
 * emtraj_plan.h - the minimum-energy planner in portable C99 (double precision, no malloc,
 * no globals, no Arduino headers).  The same code plans on the host (loaded by the Python
 * package through ctypes) and on the Teensy 4.1 (its Cortex-M7 has a double FPU).
 *
 * API
 * ---
 *   static emtraj_plan_workspace_t ws;                 // the planner's scratch (below)
 *   emtraj_plan_arc_t arcs[EMTRAJ_PLAN_MAX_ARCS];
 *   emtraj_plan_result_t res;
 *   int st = emtraj_plan(&motor, &limits, &move, EMTRAJ_PROFILE_REGENERATIVE, NULL, &ws,
 *                        arcs, EMTRAJ_PLAN_MAX_ARCS, &res);
 *   if (st != EMTRAJ_PLAN_OK) puts(res.reason);        // one line, why
 *
 * Every input is SI (rad, s, N m, ohm, V s/rad); a limit of INFINITY is no limit.  The
 * output arcs tile [0, duration] in the world frame, sorted by t0, each stored by its
 * midpoint state in the centred cosh/sinh basis (docs/method.md), and are checked
 * (boundary conditions, continuity, limits, to EMTRAJ_PLAN_CHECK_TOL relative) before
 * the call returns EMTRAJ_PLAN_OK.  No failure crashes: every one is a status code with a
 * reason in res->reason.
 *
 * The arc layout equals firmware/core's emtraj_arc_t in a double build (field for field;
 * tests/planners/test_cplan.py checks the offsets), so the table runs in emtraj_traj_eval() as it is.
 *
 * Memory.  No heap and no globals: everything large a plan needs (the move-frame arcs before
 * the split, the dissipative search's table of solved members, its candidates, the member
 * being built, the fallbacks' texts) lives in the caller's workspace,
 * EMTRAJ_PLAN_WORKSPACE_BYTES; the rest is on the stack.  On the Cortex-M7 (arm-none-eabi-gcc
 * -O2) a plan's worst case along the call graph is 5.9 KB without the libm and libc frames
 * (-fstack-usage, firmware/plan/stack_report.py), and the deepest stack painted in QEMU over
 * the paper's cases, the lab flywheel and 20 bench problems, libm and snprintf included, is
 * 6.6 KB (6.8 KB through the firmware's move command): give a plan 8 KB.  Re-entrant: two
 * calls at the same time need two workspaces (the host binding keeps one per thread; a sketch
 * a static one).
 */
#ifndef EMTRAJ_PLAN_H
#define EMTRAJ_PLAN_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Bump with every change of a struct below or of its meaning (the host checks it). */
#define EMTRAJ_PLAN_ABI_VERSION 3

/* The arc capacity that holds every plan: an optimal arc over the whole move at the largest
 * lambda tf planned (2e4) is cut into 500 pieces of k d <= 40, plus the other arcs. */
#define EMTRAJ_PLAN_MAX_ARCS 640

/* Relative tolerance of the boundary-condition and limit checks before return. */
#define EMTRAJ_PLAN_CHECK_TOL 1e-9

/* The motor and load, reduced to the motor shaft (paper section 2.1, Eq. 3). */
typedef struct {
    double inertia;          /* I, kg m^2 */
    double viscous_friction; /* F, N m s/rad */
    double constant_torque;  /* C, N m: gravity + Coulomb, for positive motion */
    double resistance;       /* Ra, ohm */
    double torque_constant;  /* kt = kv, N m/A */
    double gravity_torque;   /* G, N m: the part of C that is gravity (keeps its world sign) */
} emtraj_plan_motor_t;

/* Hard limits (absolute values); INFINITY: no limit. */
typedef struct {
    double velocity;     /* rad/s */
    double acceleration; /* rad/s^2 */
    double jerk;         /* rad/s^3 */
} emtraj_plan_limits_t;

/* A rest-to-rest move. */
typedef struct {
    double start;    /* rad */
    double end;      /* rad */
    double duration; /* s */
} emtraj_plan_move_t;

/* The profile to plan. */
#define EMTRAJ_PROFILE_REGENERATIVE 0 /* minimum of the integral of P (section 3) */
#define EMTRAJ_PROFILE_DISSIPATIVE 1  /* minimum of the integral of max(P, 0) (section 4) */
#define EMTRAJ_PROFILE_DOUBLE_S 2     /* the jerk-limited double-S of exactly the duration */
#define EMTRAJ_PROFILE_TRAPEZOID 3    /* the trapezoid of acceleration ratio tau_a (no limits) */

/* Options; NULL in emtraj_plan() means the defaults of emtraj_plan_default_options(). */
typedef struct {
    double tau_a; /* trapezoid acceleration time / duration, in (0, 0.5]; default 0.2 */
} emtraj_plan_options_t;

/* Arc kinds (the move-frame names of the Python planners; emtraj_arc_t.kind). */
#define EMTRAJ_PLAN_ARC_HOLD 0
#define EMTRAJ_PLAN_ARC_JERK_UP 1
#define EMTRAJ_PLAN_ARC_JERK_DOWN 2
#define EMTRAJ_PLAN_ARC_ACCEL 3
#define EMTRAJ_PLAN_ARC_DECEL 4
#define EMTRAJ_PLAN_ARC_OPTIMAL 5
#define EMTRAJ_PLAN_ARC_CRUISE 6
#define EMTRAJ_PLAN_ARC_COAST 7  /* zero torque */
#define EMTRAJ_PLAN_ARC_SHORT 8  /* zero voltage */

/* One arc: the layout of firmware/core's emtraj_arc_t with emtraj_real = double. */
typedef struct {
    double t0;       /* s, start time */
    double tmid;     /* s, t0 + duration/2: the origin of the local time s */
    double duration; /* s */
    double k;        /* 1/s, a'' = k^2 a (0 for polynomial arcs) */
    double p;        /* rad, position at the midpoint */
    double v;        /* rad/s */
    double a;        /* rad/s^2 */
    double j;        /* rad/s^3 */
    uint8_t kind;    /* EMTRAJ_PLAN_ARC_* */
} emtraj_plan_arc_t;

/* Status codes (emtraj_plan's return value and res->status). */
#define EMTRAJ_PLAN_OK 0
#define EMTRAJ_PLAN_E_INPUT 1      /* a parameter is NaN, negative or otherwise meaningless */
#define EMTRAJ_PLAN_E_INFEASIBLE 2 /* the duration is at or below t_min (res->tmin) */
#define EMTRAJ_PLAN_E_RANGE 3      /* lambda tf above EMTRAJ_PLAN_MAX_LAMBDA_TF */
#define EMTRAJ_PLAN_E_NO_MEMBER 4  /* no profile structure fits this move */
#define EMTRAJ_PLAN_E_CAPACITY 5   /* the arcs do not fit in the caller's table */
#define EMTRAJ_PLAN_E_INVALID 6    /* the profile failed its own check (a bug: reason says what) */
#define EMTRAJ_PLAN_E_UNSUPPORTED 7 /* a profile this build does not plan */

/* The largest lambda tf planned (lambda = sqrt(Q/R), Eq. 17). */
#define EMTRAJ_PLAN_MAX_LAMBDA_TF 2e4

/* Capacity of the case and reason strings, bytes with the NUL: the longest reason, the
 * lambda tf refusal of profile.check_rate, has about 250 characters. */
#define EMTRAJ_PLAN_TEXT 320

typedef struct {
    int status;              /* EMTRAJ_PLAN_OK or EMTRAJ_PLAN_E_* */
    uint32_t n_arcs;         /* arcs written */
    double tmin;             /* s, minimum duration under the limits */
    double energy_regen;     /* J, the integral of P */
    double energy_no_regen;  /* J, the integral of max(P, 0) */
    double lambda;           /* 1/s, sqrt(Q/R) */
    int fallback;            /* 1: the dissipative planner returned a baseline */
    char planner[24];        /* "regenerative", "dissipative", "double-s", "trapezoid" */
    char family[48];         /* the structure family that won ("A", "B+v", "arc/brake", ...) */
    char case_name[EMTRAJ_PLAN_TEXT]; /* human-readable case, as the Python planners name it */
    char reason[EMTRAJ_PLAN_TEXT];    /* why, when status != EMTRAJ_PLAN_OK */
} emtraj_plan_result_t;

void emtraj_plan_default_options(emtraj_plan_options_t *opt);

/* The planner's scratch, bytes: two tables of 64 move-frame arcs (9.2 KB), the dissipative
 * search's 768 solved members (30.7 KB), its member, candidates, descent memo and free-length
 * member (21.8 KB), the planner's output record and the fallbacks' texts and double-S
 * (2.8 KB).  emtraj_plan() checks at compile time that its private layout fits.  This is the
 * size of the host's 64-bit layout; the Cortex-M7's 32-bit one takes 64,592 of it. */
#define EMTRAJ_PLAN_WORKSPACE_BYTES 64608
/* The workspace: caller-owned, uninitialised, reused from call to call (a plan keeps
 * nothing in it between calls); the double aligns it for the engine's doubles. */
typedef union {
    unsigned char bytes[EMTRAJ_PLAN_WORKSPACE_BYTES];
    double align_;
} emtraj_plan_workspace_t;

/* Plan `profile` for the move into the caller's arc table, with the caller's workspace ws
 * (NULL: EMTRAJ_PLAN_E_INPUT); see the top of this file.  Returns res->status. */
int emtraj_plan(const emtraj_plan_motor_t *motor, const emtraj_plan_limits_t *limits,
                const emtraj_plan_move_t *move, int profile, const emtraj_plan_options_t *opt,
                emtraj_plan_workspace_t *ws,
                emtraj_plan_arc_t *arcs, uint32_t capacity, emtraj_plan_result_t *res);

/* t_min, s, of a rest-to-rest move of length |distance| (0 without limits). */
double emtraj_plan_tmin(double distance, const emtraj_plan_limits_t *limits);

/* Energies of any world arc table of this move, J: the integral of P and of max(P, 0), exact
 * to rounding (the planner's own integrals).  P is taken in the move frame (the constant
 * torque C - 2 G for a negative move); for a zero-length move (the hold) only gravity loads
 * the motor, C = G.  Either output pointer may be NULL. */
void emtraj_plan_energies(const emtraj_plan_motor_t *motor, const emtraj_plan_move_t *move,
                          const emtraj_plan_arc_t *arcs, uint32_t n_arcs,
                          double *energy_regen, double *energy_no_regen);

/* EMTRAJ_PLAN_ABI_VERSION of the compiled library. */
int emtraj_plan_abi_version(void);

#ifdef __cplusplus
}
#endif

#endif /* EMTRAJ_PLAN_H */
