/*
 * emtraj_safety.h - the supervisor: the rules that stop the axis when the
 * drive, the host or the firmware's own loops fail.  Portable C99, no
 * globals, no Arduino headers: the Teensy sketch feeds it pin levels and
 * counters, and applies what it decides through emtraj_ctrl (the tests drive
 * it the same way).
 *
 * The firmware has two contexts: the 1 kHz control tick (an interrupt) and the
 * main loop (USB commands and the log stream).  The tick calls
 * emtraj_safety_tick() before emtraj_ctrl_step(); the loop calls
 * emtraj_safety_loop() once per pass (with the tick masked, so the two never
 * see half-written fields) and emtraj_safety_tick_stalled() to watch the tick.
 *
 * Rules, checked in emtraj_safety_tick() while the drive is enabled
 * (emtraj_ctrl_drive_enabled()):
 *
 *   cause                                   after                      action
 *   the drive's fault output asserted       drive_fault_ticks in a row trip(DRIVE): drive off now
 *                                           (ignored for the first     (the drive has already
 *                                           enable_settle_ticks after  stopped driving: no ramp)
 *                                           enabling)
 *   no loop() pass                          loop_timeout_ticks         abort(LOOP_STALL)
 *   the host closed the port or is gone     the next tick              abort(HOST_LOST)
 *   (the sketch: DTR low, or the USB bus suspended)
 *   streaming, and the host takes no row    host_timeout_ticks         abort(HOST_STALLED)
 *
 * abort() is the controller's controlled stop: MOVING ramps to rest, then
 * latches the fault; at rest (ARMED, HOLDING) it latches at once.  In IDLE and
 * FAULT the drive is off and nothing is checked, so closing the terminal while
 * idle is not a fault.
 *
 * The tick itself is watched twice: the sketch feeds a hardware watchdog from
 * the tick only (a tick that stops resets the MCU, and a reset leaves the drive
 * inhibited), and loop() calls emtraj_safety_tick_stalled(): the tick counter
 * has not moved for tick_timeout_us, so loop() inhibits the drive and trips
 * TICK_STALL without waiting for the watchdog.
 */
#ifndef EMTRAJ_SAFETY_H
#define EMTRAJ_SAFETY_H

#include <stdint.h>

#include "emtraj_ctrl.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    uint32_t drive_fault_ticks;   /* ticks the drive's fault output must stay asserted (>= 1) */
    uint32_t enable_settle_ticks; /* ticks after enabling in which the fault output is not read */
    uint32_t loop_timeout_ticks;  /* ticks without a loop() pass while enabled (>= 1) */
    uint32_t host_timeout_ticks;  /* ticks without host progress while streaming (>= 1) */
    uint32_t tick_timeout_us;     /* us, loop(): a tick counter that stands still this long (>= 1) */
} emtraj_safety_config_t;

typedef struct {
    emtraj_safety_config_t cfg;
    /* written by the tick */
    uint32_t now;          /* ticks since init */
    uint32_t enabled_for;  /* consecutive ticks with the drive enabled (saturating) */
    uint32_t fault_run;    /* consecutive ticks with the drive's fault output asserted */
    /* written by loop() */
    uint32_t loop_seen;    /* now at the last loop() pass */
    uint32_t host_seen;    /* now when the host last took a row, or had none waiting */
    int host_connected;    /* the host as the last pass saw it (the sketch: DTR, bus not suspended) */
    int streaming;         /* rows are being streamed */
    uint32_t tick_seen;    /* now as loop() last saw it change */
    uint32_t tick_seen_us; /* us, loop()'s clock then */
    int tick_watched;      /* tick_seen is valid (loop() has looked once) */
} emtraj_safety_t;

/* Defaults at a 1 ms tick: 3 ticks of fault output, 20 ms settle after
 * enabling, 100 ms without a loop pass, 250 ms without host progress, 5 ms
 * without a tick. */
void emtraj_safety_default_config(emtraj_safety_config_t *cfg);

/* carries the precision in its symbol (emtraj_types.h) */
#define emtraj_safety_init EMTRAJ_PRECISION_NAME(emtraj_safety_init)

/* Check cfg and start; 0, or -1 (a zero timeout; s is then set up with the
 * defaults, so it still supervises). */
int emtraj_safety_init(emtraj_safety_t *s, const emtraj_safety_config_t *cfg);

/* The tick, before emtraj_ctrl_step(): drive_fault is the drive's fault output
 * (1 asserted, after the pin's polarity).  Applies the rules above to c and
 * returns the fault it raised this tick (EMTRAJ_FAULT_NONE if none). */
emtraj_fault_t emtraj_safety_tick(emtraj_safety_t *s, emtraj_ctrl_t *c, int drive_fault);

/* loop(), once per pass, the tick masked: host_connected (DTR and a live bus), streaming
 * (rows are due to the host), host_progress (this pass wrote a row, or none
 * was waiting).  Also restarts the loop timeout. */
void emtraj_safety_loop(emtraj_safety_t *s, int host_connected, int streaming, int host_progress);

/* loop(): 1 if the tick counter has not moved for tick_timeout_us of now_us
 * (a free-running microsecond clock; wrap-around is handled). */
int emtraj_safety_tick_stalled(emtraj_safety_t *s, uint32_t now_us);

#ifdef __cplusplus
}
#endif

#endif /* EMTRAJ_SAFETY_H */
