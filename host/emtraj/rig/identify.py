"""Identification of the axis from a log (paper section 7, Eqs. 50-55).

Two linear least-squares fits, solved with numpy.linalg.lstsq (the
Moore-Penrose solution of Eqs. 52 and 55):

    electrical (Eqs. 50-52)   v_a = Ra i_a + kt w                  -> Ra, kt
    mechanical (Eqs. 53-55)   kt i_a = I a + F w + C               -> I, F, C

with kt from the first fit (tau = kt i_a, kt = kv).  When the log moves both
ways, Coulomb friction reverses with the velocity and gravity does not, so the
mechanical regressor gets a sgn(w) column: kt i_a = I a + F w + Cc sgn(w) + G,
and C = Cc + G (the constant torque of positive motion, as model.py defines
it), gravity_torque = G.

The log (CSV, header first; '#' lines are comments) is the one that the
firmware writes, over USB serial on the Teensy and from the native simulator:
columns t, pos (encoder, rad), voltage (V), current (A) are required, state is
used when present (only MOVING and HOLDING rows are fitted).  The log's vel
column is not used.

Velocity and acceleration from the encoder position
----------------------------------------------------
scipy.signal.savgol_filter: a Savitzky-Golay filter (a least-squares
polynomial of order `polyorder` over a sliding window of `window` samples,
default 25 ms, cubic), evaluated at the window's centre.  It is centred, so it
has no delay (the log is processed offline; a causal filter of the same
window would lag by (window - 1)/2 samples).  The same filter (its smoothing
member, deriv=0) is applied to the voltage and the current too: a linear
time-invariant filter applied to every signal of a linear equation keeps the
equation, so the regressors and the regressand see the same smoothing and no
relative delay, and the noise of v_a and i_a is averaged down by the same
window.  The first and last half-windows (where the fit is one-sided) are
dropped.

The sample-and-hold timing (`sampling="tick"`, the firmware's log): the drive
holds the voltage of tick k over [t_k, t_k+1), and the log's voltage and
current at tick k are the samples just before t_k: the held voltage of the
interval that ends there, and the current at its end.  The electrical
equation holds at that instant, with w(t_k) from the position's first
derivative.  The mechanical equation is written for the interval instead:
the encoder's backward difference (pos_k - pos_k-1)/T is the exact mean
velocity of [t_k-1, t_k] (time t_k - T/2), and its filtered derivative the
mean acceleration there; the torque that produced them is the interval's mean
current, which the sample at its end misses by the back-EMF change over half
a tick (the voltage is held, La ~ 0):

    mean(i) = i(t_k) + (kt/Ra) (w(t_k) - mean(w)) = i(t_k) + (kt/Ra) (T/2) a.

Left out, that half tick biases I by -kt^2 T / (2 Ra): -1.2 % on the lab
flywheel.  With `sampling="mean"` (a DAQ that averages v and i over each
tick) no correction is made and both fits use interval means.

The current's sampling lag.  The half-tick form holds when the armature's
time constant La/Ra is far below the tick (18.5 us against 1 ms on the lab
flywheel).  When it is not, the inductance smooths the current and the sample
at the tick is the interval's mean: on the 400 W servo of
examples/servo_400w.toml at its 50 us tick (La/Ra = 0.67 ms) the half-tick
correction would be a fifth of kt i, and I came out 14 % high.  In general,
with gamma between 0 (La >> Ra T) and kt T / 2 (La = 0),

    mean(i) = i(t_k) + (gamma / Ra) a,
    v_a = Ra mean(i) + kt mean(w) + La di/dt = Ra i(t_k) + kt mean(w) + gamma a + La di/dt

(v_a is held over the interval, so the second line is exact for the interval
means).  The electrical fit therefore regresses v_a on [i, mean(w), a, di/dt]
and takes gamma and La from it, when gamma is well determined (its standard
error below a tenth of kt T / 2) and physical (in [0, kt T / 2] and La >= 0
within 3 standard errors).  On the lab flywheel it is not (the term is 9 mV
against 20 mV of noise per sample): the half-tick form is used there, with
[i, w(t_k)] as the regressor, as before.

Samples where the axis is (nearly) at rest are left out of the mechanical fit:
there the friction is static and Eq. 53 does not hold.  The threshold is 3 %
of the peak speed (at least 20 counts per second), and the mask is widened by
a window on each side so that no filtered sample straddles a stop.

Fit quality: the residual RMS of each fit and each parameter's standard
error.  Filtered samples are correlated, so the ordinary least-squares
formula would understate the errors by about the square root of the window;
the covariance is the Newey-West (heteroskedasticity- and autocorrelation-
consistent, Bartlett kernel) estimate with a lag of two windows.  The
errors of the mechanical parameters include that of kt (first order).

Refusals (EmtrajError, one line): a missing or non-numeric column, a dead
channel (non-finite, or constant: e.g. a current that reads 0 A throughout),
an axis that did not move, irregular sampling (dropped rows), and too little
excitation: a velocity that hardly varies (its standard deviation below 5 %
of its peak: e.g. a constant velocity makes w proportional to the constant
column and the current constant), a current that varies less than the
scatter of its samples, a regressor whose columns are nearly collinear
(condition number of the column-normalised regressor above 1e3), a fit that
explains too little of its signal (R^2 below 0.9), a non-physical estimate
(Ra, kt or I not positive, F negative) or a relative standard error above
`max_rel_error` (5 %) for Ra, kt or I, and, for F and C, an error of its
torque term above 5 % of the torque's RMS.
"""
from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..axis.config import tomllib
from ..axis.model import Motor
from ..errors import EmtrajError
from ..fileio import atomic_write_text
from ..planners.axisfile import axis_from_dict
from . import logfile

REQUIRED = ("t", "pos", "voltage", "current")
MOVING_STATES = (2, 3)  # emtraj_ctrl: MOVING, HOLDING
DEFAULT_WINDOW_S = 0.05
DEFAULT_POLYORDER = 3
REST_FRACTION = 0.03  # |w| below this fraction of the peak speed: at rest (static friction)
REST_MIN_COUNTS_PER_S = 20.0
DEFAULT_COUNTS_PER_REV = 4096
MAX_CONDITION = 1e3
MIN_R2 = 0.9
MAX_REL_ERROR = 0.05
MIN_SAMPLES = 200
MIN_VELOCITY_VARIATION = 0.05  # std of the velocity over the log, as a fraction of its peak
MIN_CURRENT_SNR = 1.0  # std of the filtered current over the scatter of the raw samples about it
BOTH_WAYS_FRACTION = 0.1  # each direction must hold this fraction of the moving samples
HAC_LAG_WINDOWS = 2
# the hint of the refusals on precision: also the way out when the log already is the excitation
EXCITE_HINT = ("log the excitation move (emtraj sim --excite, emtraj flash --gen AXIS --excite); if this log is "
               "that move, a longer log or less measurement noise, and on a fast axis a [controller] period "
               "below tau_m/2 (emtraj plan warns)")
LAG_MAX_REL_ERROR = 0.1  # the fitted sampling lag is used when its std error is below this x kt T / 2
SAMPLINGS = ("tick", "mean")
PARAMS = ("inertia", "viscous_friction", "constant_torque", "resistance", "torque_constant")
SYMBOLS = {"inertia": ("I", "kg m^2"), "viscous_friction": ("F", "N m s/rad"),
           "constant_torque": ("C", "N m"), "resistance": ("Ra", "ohm"),
           "torque_constant": ("kt", "N m/A"), "gravity_torque": ("G", "N m")}


# -- the log ------------------------------------------------------------------------------------
def read_log(source) -> dict:
    """A firmware/simulator log as {column: float array} (emtraj.rig.logfile), with the columns
    identification needs."""
    return logfile.read_log(source, REQUIRED, "identify needs t, pos, voltage and current, as the "
                                              "firmware logs them")


# -- the result ---------------------------------------------------------------------------------
@dataclass
class Fit:
    names: tuple
    coef: np.ndarray
    cov: np.ndarray
    rms: float  # residual RMS
    r2: float
    condition: float
    n: int

    @property
    def stderr(self) -> np.ndarray:
        return np.sqrt(np.maximum(np.diag(self.cov), 0.0))


@dataclass
class Identification:
    params: dict  # the five [motor] values (and gravity_torque)
    stderr: dict
    electrical: Fit
    mechanical: Fit
    sample_period: float
    window: int
    polyorder: int
    sampling: str
    bidirectional: bool
    rest_threshold: float  # rad/s
    rows: int
    notes: list = field(default_factory=list)
    current_lag: float | None = None  # gamma, V s^2/rad: mean(i) - i_k = (gamma / Ra) a (tick sampling)
    inductance: float | None = None  # La, H, fitted with it (None: La = 0 assumed, or mean sampling)

    def motor(self) -> Motor:
        p = self.params
        return Motor(p["inertia"], p["viscous_friction"], p["constant_torque"], p["resistance"],
                     p["torque_constant"], p.get("gravity_torque", 0.0))

    def rel_error(self, name: str) -> float:
        v = self.params[name]
        return self.stderr[name] / abs(v) if v != 0.0 else math.inf

    def as_dict(self) -> dict:
        return {
            "params": dict(self.params), "stderr": dict(self.stderr),
            "electrical": {"residual_rms_V": self.electrical.rms, "r2": self.electrical.r2,
                           "condition": self.electrical.condition, "samples": self.electrical.n,
                           "regressors": list(self.electrical.names), "current_lag_V_s2_rad": self.current_lag,
                           "inductance_H": self.inductance},
            "mechanical": {"residual_rms_Nm": self.mechanical.rms, "r2": self.mechanical.r2,
                           "condition": self.mechanical.condition, "samples": self.mechanical.n,
                           "regressors": list(self.mechanical.names)},
            "filter": {"kind": "savgol", "window_samples": self.window, "window_s": self.window * self.sample_period,
                       "polyorder": self.polyorder, "sample_period_s": self.sample_period},
            "sampling": self.sampling, "bidirectional": self.bidirectional,
            "rest_threshold_rad_s": self.rest_threshold, "rows": self.rows, "notes": list(self.notes),
        }

    def report(self, truth: Motor | None = None) -> str:
        """The fit quality as text (truth: also the error against known values)."""
        e, m = self.electrical, self.mechanical
        lines = [f"identified from {self.rows} rows at {1e3 * self.sample_period:g} ms: Savitzky-Golay "
                 f"{self.window} samples ({1e3 * self.window * self.sample_period:g} ms), order {self.polyorder}, "
                 f"centred (no delay); current sampled at the {'tick' if self.sampling == 'tick' else 'tick mean'}",
                 f"electrical  v_a = Ra i + kt w{' + gamma a + La di/dt' if len(e.names) > 2 else ''}: "
                 f"{e.n} samples, residual RMS {e.rms:.4g} V, R^2 {e.r2:.6f}, "
                 f"condition {e.condition:.3g}",
                 f"mechanical  kt i = {' + '.join(_term_names(m.names))}: {m.n} samples, residual RMS "
                 f"{m.rms:.4g} N m, R^2 {m.r2:.6f}, condition {m.condition:.3g}",
                 "  parameter               value        std error    rel."
                 + ("     true         error" if truth is not None else "")]
        order = list(PARAMS) + (["gravity_torque"] if self.bidirectional else [])
        for name in order:
            sym, unit = SYMBOLS[name]
            v, s = self.params[name], self.stderr[name]
            rel = f"{100 * s / abs(v):6.2f} %" if v != 0 else "    -   "
            row = f"  {sym:<3} {unit:<11} {v:14.6g} {s:12.3g}  {rel}"
            if truth is not None:
                tv = getattr(truth, name)
                err = f"{100 * (v / tv - 1):+7.2f} %" if tv != 0 else f"{v - tv:+.3g}"
                row += f"  {tv:11.6g}  {err}"
            lines.append(row)
        lines += [f"note: {n}" for n in self.notes]
        return "\n".join(lines)


TERMS = {"a": "I a", "w": "F w", "one": "C", "sgn": "Cc sgn(w)", "grav": "G"}


def _term_names(names):
    return [TERMS[n] for n in names]


# -- the regression -----------------------------------------------------------------------------
def _hac_cov(X: np.ndarray, resid: np.ndarray, lag: int) -> np.ndarray:
    """Newey-West covariance of the least-squares coefficients (Bartlett kernel)."""
    g = X * resid[:, None]
    n, m = g.shape
    L = min(lag, n - 1)
    # the lagged cross-products G_k = sum_t g[t+k] g[t]^T for k = 0..L, all at once by FFT
    # (a correlation per pair of columns: O(n log n), where the direct sums are O(n L))
    nfft = 1 << int(math.ceil(math.log2(n + L + 1)))
    F = np.fft.rfft(g, n=nfft, axis=0)
    corr = np.empty((L + 1, m, m))
    for i in range(m):  # one row of pairs at a time: memory n m, not n m^2
        corr[:, i, :] = np.fft.irfft(F[:, i:i + 1] * np.conj(F), n=nfft, axis=0)[:L + 1]
    w = 1.0 - np.arange(1, L + 1) / (lag + 1.0)
    G = np.tensordot(w, corr[1:], axes=(0, 0))
    S = corr[0] + G + G.T
    XtX_inv = np.linalg.pinv(X.T @ X)
    return XtX_inv @ S @ XtX_inv


def _condition(X: np.ndarray) -> float:
    norms = np.linalg.norm(X, axis=0)
    if np.any(norms == 0.0):
        return math.inf
    return float(np.linalg.cond(X / norms))


def fit(X: np.ndarray, y: np.ndarray, names: tuple, lag: int) -> Fit:
    coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    resid = y - X @ coef
    ss_tot = float(np.sum((y - np.mean(y)) ** 2))
    r2 = 1.0 - float(resid @ resid) / ss_tot if ss_tot > 0.0 else 0.0
    return Fit(names, coef, _hac_cov(X, resid, lag), float(np.sqrt(np.mean(resid ** 2))), r2, _condition(X), len(y))


def _odd_window(window_s: float, period: float, polyorder: int) -> int:
    n = int(round(window_s / period))
    n = max(n, polyorder + 2)
    return n + 1 if n % 2 == 0 else n


def _check_channel(name: str, x: np.ndarray, unit: str) -> None:
    finite = np.isfinite(x)
    if not finite.any():
        raise EmtrajError(f"dead channel: the log's {name} is not a number in any row (no {name} "
                          "measurement: fit the ADC front end, or merge the DAQ's samples into the log)")
    if not finite.all():
        raise EmtrajError(f"the log's {name} is not a number in {int((~finite).sum())} of {len(x)} rows")
    if np.ptp(x) == 0.0:
        raise EmtrajError(f"dead channel: the log's {name} reads {x[0]:g} {unit} in every row")


def identify(log, window_s: float = DEFAULT_WINDOW_S, polyorder: int = DEFAULT_POLYORDER,
             sampling: str = "tick", counts_per_rev: int | None = None,
             max_rel_error: float = MAX_REL_ERROR, min_r2: float = MIN_R2) -> Identification:
    """Fit Eqs. 50-55 to a log (a path, CSV text or a {column: array} dict); see the module doc.

    The steps, each its own function: check the options, take the rows of the move, check the
    channels and the sampling, filter, check the excitation, the electrical fit (Eqs. 50-52,
    with the current's sampling lag), the mechanical fit (Eqs. 53-55) on the samples in
    motion, and its parameters with their errors."""
    _check_options(sampling, polyorder, window_s)
    notes = []
    t, pos, volt, cur = _move_rows(log, notes)
    T = _check_log(t, pos, volt, cur)
    sig = _filter(T, pos, volt, cur, polyorder, window_s, sampling)
    _check_excitation(sig)
    fe, gamma, inductance = _electrical_fit(sig, sampling)
    Ra, kt, se_Ra, se_kt = _electrical_params(fe, max_rel_error, min_r2)
    if sampling == "tick" and gamma is None:
        gamma = kt * 0.5 * T  # La = 0: the back-EMF change over half a tick
    mech = _mechanical_fit(sig, sampling, gamma, Ra, kt, counts_per_rev, min_r2, notes)
    mech_params, mech_stderr = _mechanical_params(mech, kt, se_kt, max_rel_error, notes)
    electrical = {"resistance": (Ra, se_Ra), "torque_constant": (kt, se_kt)}
    order = (*PARAMS, "gravity_torque")  # the order of the report and of the axis file
    params = {k: electrical[k][0] if k in electrical else mech_params[k] for k in order}
    stderr = {k: electrical[k][1] if k in electrical else mech_stderr[k] for k in order}
    return Identification(params, stderr, fe, mech.fit, T, sig.window, polyorder, sampling, mech.both,
                          mech.threshold, sig.n, notes, gamma, inductance)


def _check_options(sampling: str, polyorder: int, window_s: float) -> None:
    """The identification's own options (the CLI's --sampling, --polyorder, --window)."""
    if sampling not in SAMPLINGS:
        raise EmtrajError(f"sampling must be one of {', '.join(SAMPLINGS)}, not {sampling!r}")
    if not (isinstance(polyorder, int) and 2 <= polyorder <= 6):
        raise EmtrajError(f"the filter's polynomial order must be an integer in [2, 6], not {polyorder!r}")
    if not (math.isfinite(window_s) and window_s > 0.0):
        raise EmtrajError(f"the filter window must be a positive number of seconds, not {window_s}")


def _move_rows(log, notes: list) -> tuple:
    """t, pos, voltage and current of the move: the log's first contiguous run of MOVING and
    HOLDING rows when it has a state column (a fault ends the run), else every row."""
    d = log if isinstance(log, dict) else read_log(log)
    missing = [c for c in REQUIRED if c not in d]
    if missing:
        raise EmtrajError(f"the log has no column {', '.join(missing)}")
    t, pos, volt, cur = (np.asarray(d[c], dtype=float) for c in REQUIRED)
    if "state" in d:
        st = np.asarray(d["state"])
        keep = np.isin(st, MOVING_STATES)
        if keep.sum() < len(st):
            if (st == 4).any():
                notes.append(f"the controller faulted: {int((st == 4).sum())} FAULT rows left out")
            idx = np.flatnonzero(keep)
            if len(idx) == 0:
                raise EmtrajError("the log has no MOVING or HOLDING rows (state 2 or 3): the move never ran")
            # one contiguous run of the move (a fault ends it)
            gaps = np.flatnonzero(np.diff(idx) > 1)
            stop = idx[gaps[0]] + 1 if len(gaps) else idx[-1] + 1
            t, pos, volt, cur = (x[idx[0]:stop] for x in (t, pos, volt, cur))
    return t, pos, volt, cur


def _check_log(t, pos, volt, cur) -> float:
    """Enough rows, live channels, a moving encoder and even sampling; returns the sample period (s)."""
    n = len(t)
    if n < MIN_SAMPLES:
        raise EmtrajError(f"the log has {n} usable rows: identification needs at least {MIN_SAMPLES} "
                          "(run the excitation move)")
    for name, x, unit in (("t", t, "s"), ("pos", pos, "rad"), ("voltage", volt, "V"), ("current", cur, "A")):
        if name == "pos" and np.isfinite(x).all() and np.ptp(x) == 0.0:
            raise EmtrajError(f"the axis did not move: the encoder reads {x[0]:g} rad in every row "
                              "(dead encoder channel, or the drive is not enabled)")
        _check_channel(name, x, unit)
    dt = np.diff(t)
    T = float(np.median(dt))
    if not T > 0.0:
        raise EmtrajError("the log's time column does not increase")
    bad = np.flatnonzero(np.abs(dt - T) > 0.01 * T)
    if len(bad):
        k = bad[0]
        raise EmtrajError(f"the log is not sampled evenly: {dt[k]:.6g} s between rows at t = {t[k]:.6g} s "
                          f"(the period is {T:.6g} s; rows were dropped?)")
    return T


@dataclass
class _Filtered:
    """The log through the Savitzky-Golay filter (module doc): interval means and tick values."""
    period: float  # T, s
    window: int  # W, samples (odd)
    polyorder: int
    cur: np.ndarray  # the raw current samples, A
    w_m: np.ndarray  # filtered mean velocity of each interval [t_k-1, t_k], rad/s
    a_m: np.ndarray  # its filtered derivative: the interval's mean acceleration, rad/s^2
    w_tick: np.ndarray  # the velocity the electrical fit uses: at the tick, or the interval mean, rad/s
    volt_f: np.ndarray  # filtered voltage, V
    cur_f: np.ndarray  # filtered current, A

    @property
    def n(self) -> int:
        return len(self.cur)

    @property
    def half(self) -> int:
        """The half-window dropped at each end (where the filter's fit is one-sided)."""
        return self.window // 2

    @property
    def inner(self) -> slice:
        return slice(self.half, self.n - self.half)

    @property
    def lag(self) -> int:
        """The Newey-West lag of the fits, in samples."""
        return HAC_LAG_WINDOWS * self.window

    def smooth(self, x, deriv: int = 0) -> np.ndarray:
        return _savgol(x, self.window, self.polyorder, self.period, deriv)


def _savgol(x, window: int, polyorder: int, period: float, deriv: int = 0) -> np.ndarray:
    """The centred Savitzky-Golay filter of the module doc (its deriv-th derivative)."""
    # scipy.signal costs about 0.6 s of import: only identification pays it
    from scipy.signal import savgol_filter
    return savgol_filter(x, window, polyorder, deriv=deriv, delta=period, mode="interp")


def _filter(T: float, pos, volt, cur, polyorder: int, window_s: float, sampling: str) -> _Filtered:
    """Velocity and acceleration from the encoder, and the same smoothing of v and i (module doc)."""
    W = _odd_window(window_s, T, polyorder)
    n = len(pos)
    if n < 4 * W:
        raise EmtrajError(f"the log has {n} rows, too few for a {W}-sample filter window")

    def sg(x, deriv=0):
        return _savgol(x, W, polyorder, T, deriv)

    # interval means: the backward difference is the exact mean velocity of [t_k-1, t_k]
    wbar = np.empty(n)
    wbar[1:] = np.diff(pos) / T
    wbar[0] = wbar[1]
    w_m, a_m = sg(wbar), sg(wbar, 1)
    # electrical: at the tick (sampled values), or on the interval means
    w_tick = sg(pos, 1) if sampling == "tick" else w_m
    return _Filtered(T, W, polyorder, cur, w_m, a_m, w_tick, sg(volt), sg(cur))


def _check_excitation(sig: _Filtered) -> None:
    """Before any fit: a velocity that varies, a current that varies more than its own noise (the
    raw samples' scatter about the filtered ones), and an electrical regressor [i, w] that is not
    nearly collinear."""
    sl, w_tick, if_ = sig.inner, sig.w_tick, sig.cur_f
    w_std, w_peak = float(np.std(w_tick[sl])), float(np.max(np.abs(w_tick[sl])))
    if w_std < MIN_VELOCITY_VARIATION * w_peak:
        raise EmtrajError(f"too little excitation: the velocity is nearly constant ({np.mean(w_tick[sl]):.4g} rad/s, "
                          f"std {w_std:.3g} rad/s), so Ra and kt, and F and C, cannot be told apart; log the "
                          "excitation move (emtraj sim --excite, emtraj flash --gen AXIS --excite)")
    i_sig, i_noise = float(np.std(if_[sl])), float(np.std((sig.cur - if_)[sl]))
    if i_sig < MIN_CURRENT_SNR * i_noise:
        raise EmtrajError(f"too little excitation: the current varies less than its noise (std {i_sig:.3g} A of the "
                          f"filtered current against {i_noise:.3g} A of scatter): the log needs accelerations; log "
                          "the excitation move")
    cond_e = _condition(_electrical_regressor(sig))
    if not cond_e < MAX_CONDITION:
        raise EmtrajError(f"too little excitation: the current and the velocity are nearly proportional over the "
                          f"log (condition number {cond_e:.3g} of the electrical regressor [i, w]), so Ra and kt "
                          "cannot be told apart; log the excitation move (emtraj sim --excite, emtraj flash "
                          "--excite)")


def _electrical_regressor(sig: _Filtered) -> np.ndarray:
    """[i, w] of Eq. 51 (the half-tick form)."""
    sl = sig.inner
    return np.column_stack([sig.cur_f[sl], sig.w_tick[sl]])


def _electrical_fit(sig: _Filtered, sampling: str) -> tuple:
    """(Fit, gamma, La) of v_a = Ra i + kt w (Eqs. 50-52): with tick sampling, first the form with
    the current's sampling lag, v_a = Ra i_k + kt mean(w) + gamma a + La di/dt, kept only when
    gamma is well determined and physical (module doc, "The current's sampling lag"); gamma and
    La are None when the half-tick form is used."""
    sl = sig.inner
    ye = sig.volt_f[sl]
    if sampling == "tick":
        # the held voltage of [t_k-1, t_k] = Ra mean(i) + kt mean(w) + La di/dt, and the sample i_k
        # is mean(i) - (gamma / Ra) a, gamma between 0 (La >> T Ra) and kt T / 2 (La = 0)
        Xl = np.column_stack([sig.cur_f[sl], sig.w_m[sl], sig.a_m[sl], sig.smooth(sig.cur, 1)[sl]])
        if _condition(Xl) < MAX_CONDITION:
            fl = fit(Xl, ye, ("i", "w", "a", "di"), sig.lag)
            g, se_g, g_max = float(fl.coef[2]), float(fl.stderr[2]), float(fl.coef[1]) * 0.5 * sig.period
            # kept only when it is well determined and physical: 0 <= gamma <= kt T / 2, La >= 0
            if (se_g < LAG_MAX_REL_ERROR * g_max and -3.0 * se_g <= g <= g_max + 3.0 * se_g
                    and fl.coef[3] > -3.0 * fl.stderr[3]):
                return fl, min(max(g, 0.0), g_max), max(float(fl.coef[3]), 0.0)
    return fit(_electrical_regressor(sig), ye, ("i", "w"), sig.lag), None, None


def _electrical_params(fe: Fit, max_rel_error: float, min_r2: float) -> tuple:
    """Ra, kt and their standard errors, refused when the fit explains too little, is not
    physical or too imprecise."""
    Ra, kt = (float(x) for x in fe.coef[:2])
    se_Ra, se_kt = (float(x) for x in fe.stderr[:2])
    if fe.r2 < min_r2:
        raise EmtrajError(f"the voltage does not follow v_a = Ra i + kt w (R^2 = {fe.r2:.3g}): a bad voltage or "
                          "current channel (scale, sign, wiring), or too little excitation against the noise")
    if not (Ra > 0.0 and kt > 0.0):
        raise EmtrajError(f"non-physical electrical fit (Ra = {Ra:.4g} ohm, kt = {kt:.4g} N m/A): check the signs "
                          "of the voltage, current and encoder channels")
    for sym, v, s in (("Ra", Ra, se_Ra), ("kt", kt, se_kt)):
        if s > max_rel_error * v:
            raise EmtrajError(f"too little excitation: {sym} = {v:.4g} has a relative standard error of "
                              f"{100 * s / v:.3g} % (limit {100 * max_rel_error:g} %); {EXCITE_HINT}")
    return Ra, kt, se_Ra, se_kt


@dataclass
class _Mechanical:
    """The mechanical fit (Eqs. 53-55) and what its parameters are read with."""
    fit: Fit  # kt i = I a + F w + C (one way), or + Cc sgn(w) + G (both ways)
    both: bool  # the log moves both ways (gravity separated from Coulomb friction)
    negative_only: bool  # one way, and that way negative: C = -(the constant column's coefficient)
    threshold: float  # |w| at and below which the axis is at rest, rad/s
    tau: np.ndarray  # the fitted torque kt i of the samples used, N m
    w: np.ndarray  # their velocity, rad/s


def _motion_mask(sig: _Filtered, counts_per_rev: int | None) -> tuple:
    """(the samples in motion for the mechanical fit, the rest threshold in rad/s): |w| above
    REST_FRACTION of the peak (at least REST_MIN_COUNTS_PER_S counts), with the rest widened by
    a window on each side so that no filtered sample straddles a stop."""
    n, h, W, w_m = sig.n, sig.half, sig.window, sig.w_m
    q = 2.0 * math.pi / (counts_per_rev or DEFAULT_COUNTS_PER_REV)
    peak = float(np.max(np.abs(w_m[sig.inner])))
    thr = max(REST_FRACTION * peak, REST_MIN_COUNTS_PER_S * q)
    moving = np.abs(w_m) > thr
    moving[:h + 1] = False
    moving[n - h:] = False
    # widen the rest mask by a window: no filtered sample straddles a stop
    rest = ~moving
    rest_wide = np.convolve(rest.astype(float), np.ones(2 * W + 1), mode="same") > 0
    return moving & ~rest_wide, thr


def _mechanical_fit(sig: _Filtered, sampling: str, gamma, Ra: float, kt: float, counts_per_rev,
                    min_r2: float, notes: list) -> _Mechanical:
    """kt i = I a + F w + C on the intervals [t_k-1, t_k] in motion (Eqs. 53-55), with a sgn(w)
    column when the log moves both ways; the current sampled at the tick is moved to the
    interval's mean first (module doc)."""
    a_m, w_m = sig.a_m, sig.w_m
    cur_m = sig.cur + (gamma / Ra) * a_m if sampling == "tick" else sig.cur
    tau = kt * sig.smooth(cur_m)
    use, thr = _motion_mask(sig, counts_per_rev)
    if use.sum() < MIN_SAMPLES:
        raise EmtrajError(f"too little excitation: only {int(use.sum())} samples in motion (|w| > {thr:.3g} rad/s) "
                          "for the mechanical fit; log the excitation move")
    sgn = np.sign(w_m[use])
    both = bool(min((sgn > 0).mean(), (sgn < 0).mean()) >= BOTH_WAYS_FRACTION)
    cols = [a_m[use], w_m[use]]
    names = ["a", "w"]
    if both:
        cols += [sgn, np.ones(int(use.sum()))]
        names += ["sgn", "grav"]
    else:
        cols.append(np.ones(int(use.sum())))
        names.append("one")
        if (sgn < 0).mean() > 0.5:
            notes.append("the log moves in the negative direction only: C is taken as pure Coulomb friction "
                         "(no gravity part can be separated)")
    Xm = np.column_stack(cols)
    ym = tau[use]
    cond_m = _condition(Xm)
    if not cond_m < MAX_CONDITION:
        rng = np.ptp(w_m[use])
        raise EmtrajError(f"too little excitation: the mechanical regressor [{', '.join(names)}] is nearly "
                          f"collinear (condition number {cond_m:.3g}; the velocity spans {rng:.3g} rad/s, the "
                          f"acceleration RMS is {np.sqrt(np.mean(a_m[use] ** 2)):.3g} rad/s^2); I, F and C need "
                          "varying accelerations at several velocities: log the excitation move")
    fm = fit(Xm, ym, tuple(names), sig.lag)
    if fm.r2 < min_r2:
        raise EmtrajError(f"the torque kt i does not follow I a + F w + C (R^2 = {fm.r2:.3g}): too little "
                          "acceleration against the noise, or a bad current or encoder channel")
    return _Mechanical(fm, both, (sgn < 0).mean() > 0.5, float(thr), ym, w_m[use])


def _mechanical_params(mech: _Mechanical, kt: float, se_kt: float, max_rel_error: float, notes: list) -> tuple:
    """({inertia, viscous_friction, constant_torque, gravity_torque}, their standard errors): the
    errors include that of kt (first order), and the estimates are refused when not physical or
    too imprecise (module doc)."""
    fm = mech.fit
    # errors: the mechanical coefficients are kt * b, b fitted on i (first order in kt's error)
    b = fm.coef / kt
    cov_b = fm.cov / kt ** 2
    se = np.sqrt(np.maximum(kt ** 2 * np.diag(cov_b) + (b * se_kt) ** 2, 0.0))
    vals = dict(zip(fm.names, (float(x) for x in fm.coef)))
    errs = dict(zip(fm.names, (float(x) for x in se)))
    I, F = vals["a"], vals["w"]
    if mech.both:
        C, G = vals["sgn"] + vals["grav"], vals["grav"]
        se_C = math.sqrt(errs["sgn"] ** 2 + errs["grav"] ** 2 + 2 * float(fm.cov[2, 3]))
        se_G = errs["grav"]
    else:
        C = -vals["one"] if mech.negative_only else vals["one"]
        G, se_C, se_G = 0.0, errs["one"], 0.0
    if not I > 0.0:
        raise EmtrajError(f"non-physical mechanical fit: I = {I:.4g} kg m^2 (too little acceleration, or the "
                          "encoder counts the other way than the current)")
    if errs["a"] > max_rel_error * I:
        raise EmtrajError(f"too little excitation: I = {I:.4g} kg m^2 has a relative standard error of "
                          f"{100 * errs['a'] / I:.3g} % (limit {100 * max_rel_error:g} %): the log needs larger "
                          f"accelerations; {EXCITE_HINT}")
    tau_rms = float(np.sqrt(np.mean(mech.tau ** 2)))
    w_rms = float(np.sqrt(np.mean(mech.w ** 2)))
    if errs["w"] * w_rms > max_rel_error * tau_rms or se_C > max_rel_error * tau_rms:
        raise EmtrajError(f"too little excitation: F and C are poorly separated (F = {F:.4g} +- {errs['w']:.2g}, "
                          f"C = {C:.4g} +- {se_C:.2g}): the log needs cruises at several velocities; log the "
                          "excitation move")
    if F < 0.0:
        if -F > 2.0 * errs["w"]:
            raise EmtrajError(f"non-physical mechanical fit: F = {F:.4g} N m s/rad is negative")
        notes.append(f"F = {F:.3g} is negative but within 2 standard errors of 0: written as 0")
        F = 0.0
    return ({"inertia": I, "viscous_friction": F, "constant_torque": C, "gravity_torque": G},
            {"inertia": errs["a"], "viscous_friction": errs["w"], "constant_torque": se_C, "gravity_torque": se_G})


# -- output -------------------------------------------------------------------------------------
def _toml_value(x) -> str:
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, int):
        return str(x)
    if isinstance(x, float):
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        return repr(x)
    if isinstance(x, str):
        return json.dumps(x)  # a TOML basic string is a JSON string for these characters
    raise EmtrajError(f"cannot write {x!r} to TOML")


def motor_section(ident: Identification, source: str = "", gravity: float | None = None) -> str:
    """The [motor] table with each value's standard error as a comment.

    gravity: the base file's gravity_torque, kept when the log moved one way only
    (it cannot separate gravity from Coulomb friction: C is their sum either way).
    """
    lines = [f"[motor]                     # identified (emtraj identify{(' ' + source) if source else ''}; "
             "Eqs. 50-55), +- one standard error"]
    keys = list(PARAMS) + (["gravity_torque"] if ident.bidirectional else [])
    for k in keys:
        sym, unit = SYMBOLS[k]
        lines.append(f"{k} = {_toml_value(float(ident.params[k]))}  # {sym}, {unit}, +- {ident.stderr[k]:.2g}")
    if not ident.bidirectional and gravity:
        lines.append(f"gravity_torque = {_toml_value(float(gravity))}  # G, N m, kept from the base file "
                     "(a one-direction log does not separate it from the Coulomb part of C)")
    return "\n".join(lines) + "\n"


def axis_text(ident: Identification, base_text: str | None = None, log: dict | None = None,
              source: str = "") -> str:
    """A complete axis file: the base file with its [motor] replaced, or [motor] and a [move] from the log."""
    gravity = None
    if base_text is not None:
        try:
            gravity = tomllib.loads(base_text).get("motor", {}).get("gravity_torque")
        except tomllib.TOMLDecodeError as exc:
            raise EmtrajError(f"the base axis file is not valid TOML: {exc}") from None
    motor = motor_section(ident, source, gravity if isinstance(gravity, (int, float)) else None)
    if base_text is None:
        move = ""
        if log is not None and "ref_pos" in log and len(log["ref_pos"]):
            rp = np.asarray(log["ref_pos"], dtype=float)
            dur = float(log["t"][-1] - log["t"][0])
            if "state" in log and (np.asarray(log["state"]) == 2).any():
                tt = np.asarray(log["t"])[np.asarray(log["state"]) == 2]
                dur = float(tt[-1] - tt[0]) + float(np.median(np.diff(log["t"])))
            if np.isfinite(rp).all() and dur > 0:
                move = (f"\n[move]                      # the logged move; replace it with the move to plan\n"
                        f"start = {_toml_value(float(rp[0]))}\nend = {_toml_value(float(rp[-1]))}\n"
                        f"duration = {_toml_value(dur)}\n")
        if not move:
            move = "\n[move]                      # replace with the move to plan\nstart = 0.0\nend = 1.0\nduration = 1.0\n"
        return motor + move
    # replace the [motor] table of the base file, keeping every other line (and comment)
    lines = base_text.splitlines(keepends=True)
    head = [i for i, ln in enumerate(lines) if re.match(r"\s*\[\s*motor\s*\]", ln)]
    if len(head) == 1:
        start = head[0]
        end = next((i for i in range(start + 1, len(lines)) if re.match(r"\s*\[", lines[i])), len(lines))
        # keep the blank/comment lines that lead into the next table
        while end - 1 > start and (not lines[end - 1].strip() or lines[end - 1].lstrip().startswith("#")):
            end -= 1
        return "".join(lines[:start]) + motor + "".join(lines[end:])
    return motor + "\n" + base_text


def write_axis(path, ident: Identification, base_path=None, log: dict | None = None, source: str = "") -> str:
    """Write the identified axis file atomically; returns its text.  It is validated first (load_axis)."""

    base_text = None
    if base_path is not None:
        try:
            base_text = Path(base_path).read_text(encoding="utf-8")
        except OSError as exc:
            raise EmtrajError(f"cannot read {base_path}: {exc.strerror or exc}") from None
    text = axis_text(ident, base_text, log, source)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:  # pragma: no cover - the writer's own output
        raise EmtrajError(f"the identified axis file would not be valid TOML ({exc})") from None
    axis = axis_from_dict(data, text.encode())
    m = ident.motor()
    for k in PARAMS:
        if getattr(axis.motor, k) != getattr(m, k):  # the merge went wrong: rebuild from the parsed data
            raise EmtrajError(f"could not merge [motor] into {base_path}: write without --axis")
    atomic_write_text(path, text)
    return text
