/*
 * emtraj_teensy41.ino - Teensy 4.1 glue for the emtraj position loop (paper Fig. 8).
 *
 * Thin on purpose: every decision (feed-forward, PID, saturation, state machine, faults,
 * when the drive may be enabled, the supervisor's stops, the energy window) lives in
 * firmware/core and is tested natively; this file only moves numbers between the hardware
 * and core, and applies core's decisions to the pins.  Wiring and scaling: README.md.
 *
 * Fail-safe drive enable: pin 9 HIGH enables the AMC 25A8; LOW, floating (reset, the
 * bootloader during an upload, brown-out, a crash) or an unpowered Teensy inhibits it
 * (README.md: a pull-down and a normally-closed relay across the drive's INHIBIT input).
 * The pin follows emtraj_ctrl_drive_enabled() every tick; the DAC is zeroed with it.
 *
 *   1 kHz IntervalTimer ISR, NVIC priority 32 (above USB serial and everything else, 128):
 *     sample at the tick: encoder count, ADC voltage and current (the interval that ends
 *       now, before this tick's output: identification's `--sampling tick`), drive fault
 *     energy meter (only inside the window [move start, tf + hold])
 *     supervisor (drive fault, loop stall, host lost or not reading)
 *     reference = generated trajectory at emtraj_ctrl_ref_time()
 *     drive reference = emtraj_ctrl_step_counts() -> MCP4822 over SPI -> x10 difference
 *       stage -> AMC 25A8 REF+ (+-10 V); enable pin = emtraj_ctrl_drive_enabled()
 *     one log row into a ring buffer (dropped and counted when full)
 *     feed the hardware watchdog (RTWDOG): only here, so a stuck tick resets the MCU,
 *       and a reset inhibits the drive
 *   loop(), bounded, every pass: the inhibit path (a stalled tick), DTR, at most 64 command
 *   bytes, at most 8 log rows and only as many as the USB buffers take without
 *   blocking, then the supervisor's report.
 *
 * USB serial commands (one per line of printable ASCII, 63 bytes at most: a longer line, or one
 * with another byte, is refused whole, and a line the host left unfinished when it closed the
 * port is dropped; replies start with '#', so a CSV reader skips them):
 *   move    zero the encoder at the generated move's start, arm, start; stream the log
 *   arm     zero the encoder, servo on, hold the start of the generated move
 *   start   start the armed move
 *   plan END DURATION [regen|dissip]
 *           plan a move on the target (firmware/core/emtraj_move.h), in loop(), from where the
 *           axis holds (the last move's end; idle: the encoder) to END rad in DURATION s, the
 *           drive's optimum by default; replies with t_min, both energies, the family and the
 *           planning time in us (ARM_DWT_CYCCNT), or the refusal's reason (no fault)
 *   go      run the planned move (from idle, armed or holding); stream the log
 *   stop    drive off at once (the rotor coasts)
 *   reset   clear a latched fault (back to idle, drive off)
 *   status  state, fault, metered energies of the window, dropped rows, tick timing
 *   hello   the banner again (it is also sent whenever the host opens the port)
 * plan and go are refused while the axis moves (MOVING, STOPPING) or a fault is latched.
 * move, arm and go from idle are refused while the rotor still turns (2 counts or more in the
 * last tick, 3 rad/s at 4096 counts/rev: coasting after a stop), so the servo never grabs it.
 * The host must keep the port open (DTR high, as terminals and pyserial do): closing it,
 * pulling the cable (the bus suspends), or not reading the stream for 0.25 s, stops a move
 * with a controlled ramp and a fault, and ends a hold with the drive off.
 */
#include <Arduino.h>
#include <IntervalTimer.h>
#include <QuadEncoder.h>
#include <SPI.h>

#include <stdlib.h>

#include "emtraj_glue.h"
#include "emtraj_safety.h"

/* ---- pins and scaling (README.md) --------------------------------------------------- */
#define PIN_ENC_A 0          /* ENC1 phase A (XBAR-capable pin) */
#define PIN_ENC_B 1          /* ENC1 phase B */
#define PIN_DRIVE_FAULT 2    /* AMC 25A8 FAULT OUT via a 3.3 V buffer; HIGH (or a broken wire): fault */
#define PIN_DRIVE_ENABLE 9   /* HIGH: drive enabled; pulled down, so LOW/floating inhibits (README.md) */
#define PIN_DAC_CS 10        /* MCP4822 CS; MOSI 11, SCK 13 (SPI), LDAC tied to GND */
#define DAC_SPI_HZ 20000000  /* Hz, MCP4822: up to 20 MHz */
#define DAC_MID_CODE 2048    /* channel B holds 1.024 V: the stage's zero */
#ifndef DAC_STAGE_GAIN
#define DAC_STAGE_GAIN 10.0f /* V out per V of (A - B): 100k / 10k; calibrate, see README.md */
#endif
#define DAC_VOLTS_PER_CODE 0.0005f /* V per code, MCP4822 at gain 1x (2.048 V reference) */
#define DAC_TOP_CODE 4095    /* the MCP4822's 12-bit top code */
#define TIMER_PRIORITY 32    /* NVIC: lower is more urgent; the core leaves USB and the rest at 128 */
#define TICK_US 1000         /* us, must equal [controller] period */
#define WATCHDOG_TIMEOUT_MS 20 /* ms without a tick before the RTWDOG resets the MCU */
#define RTWDOG_LPO_HZ 32000  /* Hz, the RTWDOG's low-power oscillator clock (CS.CLK = 1) */
#define COMMAND_BYTES_PER_PASS 64 /* loop(): bytes of commands read per pass */
#define ROWS_PER_PASS 8      /* loop(): log rows written per pass at most */
#define PLAN_TIMEOUT_TICKS 1000 /* ticks: the loop and host timeouts while loop() plans (at rest) */
#define TURNING_COUNTS 2     /* counts per tick (3 rad/s at 4096/rev): idle, the rotor still turns */

/* Optional armature voltage / current monitors on the Teensy ADC (0-3.3 V only!).  Leave
 * undefined when the energy is measured by an external DAQ, as in the paper (NI 9215). */
/* #define PIN_ADC_VOLTAGE A0 */
/* #define PIN_ADC_CURRENT A1 */
#define ADC_VOLTAGE_V_PER_COUNT (0.0f) /* V per count, from the divider, README.md */
#define ADC_VOLTAGE_OFFSET_COUNTS (2048.0f) /* counts at 0 V */
#define ADC_CURRENT_A_PER_COUNT (0.0f) /* A per count, from the current monitor's scaling, README.md */
#define ADC_CURRENT_OFFSET_COUNTS (2048.0f) /* counts at 0 A */

/* direct register access to the enable pin, for the fault handler (no Arduino call there) */
#define PIN_PORTCLEAR_(n) CORE_PIN##n##_PORTCLEAR
#define PIN_PORTCLEAR(n) PIN_PORTCLEAR_(n)
#define PIN_BITMASK_(n) CORE_PIN##n##_BITMASK
#define PIN_BITMASK(n) PIN_BITMASK_(n)

/* ---- state -------------------------------------------------------------------------- */
static QuadEncoder encoder(1, PIN_ENC_A, PIN_ENC_B, 0);
static IntervalTimer timer;
static emtraj_ctrl_t ctrl;
static emtraj_energy_t meter;
static emtraj_safety_t safety;
static emtraj_safety_config_t safety_cfg; /* the supervisor's timeouts (restored after a plan) */
static volatile uint32_t tick_count = 0; /* ticks since start(), for the log's t */
static volatile bool logging = false;
static volatile uint32_t tick_cycles_max = 0;  /* CPU cycles, longest tick */
static volatile uint32_t output_cycles_max = 0; /* CPU cycles, sampling to DAC write, longest */
static int32_t count_prev = 0;
static volatile uint32_t count_step = 0; /* counts, |count - count_prev| of the last tick */

typedef struct {
    float t, ref_pos, ref_vel, ref_acc, pos, vel, voltage, current, drive_ref;
    uint8_t state;
} row_t;
#define LOG_ROWS 1024 /* about 1 s of rows */
static row_t rows[LOG_ROWS];
static volatile uint32_t row_head = 0, row_tail = 0, rows_dropped = 0;

/* ---- fault handler: inhibit first ------------------------------------------------------
 * The Teensy 4 core points every exception vector, and every interrupt without a handler, at
 * unused_interrupt_vector(), which saves a crash report, stops the timers and interrupts, keeps
 * USB alive for 8 s and reboots (its temperature panic calls it too; the RTWDOG, left running,
 * resets the MCU 20 ms after the last tick).  Ours runs before it: one store to the
 * GPIO clear register (no stack, no call that could fault again), then the core's handler
 * with the exception frame untouched.  The DAC is not touched (SPI could fault); the drive
 * is inhibited, and the watchdog or the reboot brings the MCU back with the drive off. */
extern "C" void unused_interrupt_vector(void);
extern "C" __attribute__((used)) volatile uint32_t *const emtraj_fault_inhibit_reg =
    &PIN_PORTCLEAR(PIN_DRIVE_ENABLE);
extern "C" __attribute__((used)) const uint32_t emtraj_fault_inhibit_mask = PIN_BITMASK(PIN_DRIVE_ENABLE);

#if defined(__arm__)
extern "C" __attribute__((naked, used)) void emtraj_fault_isr(void)
{
    __asm__ volatile("ldr r0, =emtraj_fault_inhibit_reg\n"
                     "ldr r0, [r0]\n"
                     "ldr r1, =emtraj_fault_inhibit_mask\n"
                     "ldr r1, [r1]\n"
                     "str r1, [r0]\n"
                     "dsb\n"
                     "b unused_interrupt_vector\n"
                     ".ltorg\n");
}
#else
/* the native test build (firmware/tests/sketch_harness.cpp): the same store, then the same handler */
extern "C" void emtraj_fault_isr(void)
{
    *emtraj_fault_inhibit_reg = emtraj_fault_inhibit_mask;
    unused_interrupt_vector();
}
#endif

static void install_fault_handlers(void)
{
    /* Every vector of the RAM table that leads to the core's crash handler: the ones it left
     * at unused_interrupt_vector (NMI, HardFault, MemManage, BusFault, UsageFault, and every
     * interrupt no handler claimed; entries 0 and 1, the stack and reset, are not used from RAM),
     * and the temperature panic, whose handler (tempmon.c) calls it.  A handler attached later
     * (IntervalTimer's PIT) replaces ours as it would have replaced the core's. */
    for (int v = 2; v < NVIC_NUM_INTERRUPTS + 16; v++)
        if (_VectorsRam[v] == unused_interrupt_vector)
            _VectorsRam[v] = emtraj_fault_isr;
    _VectorsRam[16 + IRQ_TEMPERATURE_PANIC] = emtraj_fault_isr;
#if defined(__arm__)
    __asm__ volatile("dsb" ::: "memory"); /* the table is in use before the next instruction */
#endif
}

/* ---- hardware watchdog (RTWDOG, the i.MX RT1062's WDOG3) --------------------------------
 * Clocked from its 32 kHz LPO, timeout WATCHDOG_TIMEOUT_MS, no window, no interrupt, and
 * locked (CS.UPDATE = 0) until the next reset.  Fed by control_tick() only. */
static void watchdog_begin(void)
{
    CCM_CCGR5 |= CCM_CCGR5_WDOG3(CCM_CCGR_ON);
    __disable_irq();
    if (WDOG3_CS & WDOG_CS_CMD32EN) {
        WDOG3_CNT = 0xD928C520u; /* unlock key, 32-bit write */
    } else {
        WDOG3_CNT = 0xC520u; /* the same key as two 16-bit writes */
        WDOG3_CNT = 0xD928u;
    }
    while (!(WDOG3_CS & WDOG_CS_ULK)) {
    }
    WDOG3_WIN = 0;
    WDOG3_TOVAL = (uint32_t)RTWDOG_LPO_HZ * WATCHDOG_TIMEOUT_MS / 1000u;
    WDOG3_CS = WDOG_CS_EN | WDOG_CS_CLK(1) | WDOG_CS_CMD32EN | WDOG_CS_FLG;
    while (!(WDOG3_CS & WDOG_CS_RCS)) {
    }
    __enable_irq();
}

static inline void watchdog_feed(void) { WDOG3_CNT = 0xB480A602u; }

/* ---- DAC and drive enable -------------------------------------------------------------- */
static void dac_write(uint16_t word)
{
    SPI.beginTransaction(SPISettings(DAC_SPI_HZ, MSBFIRST, SPI_MODE0));
    digitalWriteFast(PIN_DAC_CS, LOW);
    SPI.transfer16(word);
    digitalWriteFast(PIN_DAC_CS, HIGH);
    SPI.endTransaction();
}

/* MCP4822 command word: bit 15 channel (0 A, 1 B), bit 13 gain (1: 1x), bit 12 active,
 * bits 11-0 the code. */
static void dac_set(uint8_t channel, int32_t code)
{
    if (code < 0)
        code = 0;
    if (code > DAC_TOP_CODE)
        code = DAC_TOP_CODE;
    dac_write((uint16_t)((channel ? 0x8000u : 0u) | 0x2000u | 0x1000u | (uint16_t)code));
}

static void drive_reference(float volts)
{
    float code = (float)DAC_MID_CODE + volts / (DAC_STAGE_GAIN * DAC_VOLTS_PER_CODE);
    dac_set(0, (int32_t)lroundf(code));
}

/* Inhibit first (one GPIO store), then the reference to 0 V: the order of every path into a
 * state that does not servo. */
static void drive_off(void)
{
    digitalWriteFast(PIN_DRIVE_ENABLE, LOW);
    drive_reference(0.0f);
}

/* The tick's output: enabled only while the controller servos (emtraj_ctrl_drive_enabled). */
static void drive_apply(float volts)
{
    if (emtraj_ctrl_drive_enabled(&ctrl)) {
        drive_reference(volts);
        digitalWriteFast(PIN_DRIVE_ENABLE, HIGH);
    } else {
        drive_off();
    }
}

static float read_voltage(void)
{
#ifdef PIN_ADC_VOLTAGE
    return ((float)analogRead(PIN_ADC_VOLTAGE) - ADC_VOLTAGE_OFFSET_COUNTS) * ADC_VOLTAGE_V_PER_COUNT;
#else
    return NAN;
#endif
}

static float read_current(void)
{
#ifdef PIN_ADC_CURRENT
    return ((float)analogRead(PIN_ADC_CURRENT) - ADC_CURRENT_OFFSET_COUNTS) * ADC_CURRENT_A_PER_COUNT;
#else
    return NAN;
#endif
}

/* ---- the 1 kHz tick ------------------------------------------------------------------ */
static void control_tick(void)
{
    const uint32_t c0 = ARM_DWT_CYCCNT;
    /* 1. sample at the tick: everything that describes the interval that ends now */
    const int32_t count = encoder.read();
    const float v = read_voltage();
    const float i = read_current();
    const int drive_fault = digitalReadFast(PIN_DRIVE_FAULT) == HIGH;
    emtraj_ref_t ref;
    emtraj_real out;
    int64_t step;
    uint32_t c1, c2;

    /* 2. the energy of that interval, inside [move start, tf + hold] only (NaN: no ADC) */
    if (emtraj_ctrl_energy_window(&ctrl))
        emtraj_energy_add(&meter, v, i, (emtraj_real)(TICK_US * 1e-6f));
    /* 3. the supervisor may stop the move or latch a fault before this tick's output */
    emtraj_safety_tick(&safety, &ctrl, drive_fault);
    /* 4. the loop, and its output for [t_k, t_k+1) */
    emtraj_glue_eval(emtraj_ctrl_ref_time(&ctrl), &ref);
    out = emtraj_ctrl_step_counts(&ctrl, &ref, count);
    drive_apply(out);
    c1 = ARM_DWT_CYCCNT;

    /* the encoder's step over this tick, in 64 bits: two int32 counts differ by up to 2^32 - 1 */
    step = (int64_t)count - (int64_t)count_prev;
    count_step = (uint32_t)(step < 0 ? -step : step);
    count_prev = count;
    if (logging) {
        const uint32_t next = (row_head + 1u) % LOG_ROWS;
        if (next == row_tail) {
            rows_dropped++; /* the host is slower than the stream: drop, never block */
        } else {
            row_t *r = &rows[row_head];
            r->t = (float)tick_count * (TICK_US * 1e-6f);
            r->ref_pos = ref.pos;
            r->ref_vel = ref.vel;
            r->ref_acc = ref.acc;
            r->pos = (float)(ctrl.cfg.encoder_origin + (double)count * ctrl.cfg.encoder_rad_per_count);
            r->vel = (float)((double)step * ctrl.cfg.encoder_rad_per_count / (TICK_US * 1e-6));
            r->voltage = v;
            r->current = i;
            r->drive_ref = out;
            r->state = (uint8_t)emtraj_ctrl_state(&ctrl);
            row_head = next;
        }
        tick_count++;
    }
    c2 = ARM_DWT_CYCCNT;
    if (c1 - c0 > output_cycles_max)
        output_cycles_max = c1 - c0;
    if (c2 - c0 > tick_cycles_max)
        tick_cycles_max = c2 - c0;
    watchdog_feed(); /* the only feed: a tick that stops resets the MCU, drive inhibited */
}

/* ---- replies that never block ------------------------------------------------------------ */
static void reply(const char *text)
{
    const int n = (int)strlen(text);
    if (Serial.availableForWrite() >= n)
        Serial.write(text);
}

static void print_banner(void)
{
    char buf[240];
    emtraj_state_t st;
    emtraj_fault_t f;
    noInterrupts();
    st = emtraj_ctrl_state(&ctrl);
    f = emtraj_ctrl_fault(&ctrl);
    interrupts();
    snprintf(buf, sizeof buf,
             "# emtraj Teensy 4.1: %s move, tf %.4f s, core in %s, state %s fault %s; commands: move arm start "
             "plan go stop reset status hello\n",
             emtraj_glue_planner(), (double)emtraj_glue_duration(), EMTRAJ_PRECISION_TEXT, emtraj_state_name(st),
             emtraj_fault_name(f));
    reply(buf);
}

static void print_status(void)
{
    emtraj_ctrl_t c;
    emtraj_energy_t m;
    uint32_t dropped, tick_cyc, out_cyc, window_ticks;
    char buf[352];
    /* one consistent snapshot of what the tick writes */
    noInterrupts();
    c = ctrl;
    m = meter;
    dropped = rows_dropped;
    tick_cyc = tick_cycles_max;
    out_cyc = output_cycles_max;
    interrupts();
    /* the window so far: the ticks since start, up to its end at tf + hold */
    window_ticks = c.run_ticks < c.window_ticks ? c.run_ticks : c.window_ticks;
    snprintf(buf, sizeof buf,
             "# state %s fault %s t %.4f s E %.6f J E_no_regen %.6f J window %.4f s (%s) metered %.4f s "
             "rows_dropped %lu tick_max %.1f us output_after %.1f us drive_fault_in %d\n",
             emtraj_state_name(emtraj_ctrl_state(&c)), emtraj_fault_name(emtraj_ctrl_fault(&c)),
             (double)emtraj_ctrl_ref_time(&c), (double)emtraj_energy_regen(&m), (double)emtraj_energy_no_regen(&m),
             (double)window_ticks * (double)c.cfg.period, emtraj_ctrl_energy_window(&c) ? "open" : "closed",
             (double)emtraj_energy_time(&m),
             (unsigned long)dropped, tick_cyc * 1e6 / (double)F_CPU_ACTUAL, out_cyc * 1e6 / (double)F_CPU_ACTUAL,
             digitalReadFast(PIN_DRIVE_FAULT) == HIGH); /* the raw input: read while idle too */
    reply(buf);
}

/* ---- commands ------------------------------------------------------------------------- */
/* Idle, with the rotor still turning (coasting after `stop`, a drive fault or a reset): the
 * servo must not start on it, or it would grab the rotor at speed with the full voltage until
 * the following error trips.  Call with the tick masked. */
static bool rotor_turning(void)
{
    return emtraj_ctrl_state(&ctrl) == EMTRAJ_STATE_IDLE && count_step >= TURNING_COUNTS;
}

#define TURNING_REASON "the rotor is turning: wait until it is at rest"

#define ARM_OK 0
#define ARM_NOT_IDLE 1
#define ARM_TURNING 2

static int arm(void)
{
    int st = ARM_NOT_IDLE;
    noInterrupts();
    /* the generated move, from here (a planned one runs with `go`) */
    if (rotor_turning()) {
        st = ARM_TURNING;
    } else if (emtraj_ctrl_state(&ctrl) == EMTRAJ_STATE_IDLE && emtraj_glue_use_default(&ctrl) == 0) {
        encoder.write(0); /* the move's start is here */
        count_prev = 0;
        emtraj_energy_init(&meter);
        if (emtraj_ctrl_arm(&ctrl, emtraj_glue_duration()) == 0)
            st = ARM_OK;
    }
    interrupts();
    return st;
}

/* The axis position from the encoder, rad (as the controller forms it). */
static double measured_position(void)
{
    int32_t count;
    noInterrupts();
    count = encoder.read();
    interrupts();
    return ctrl.cfg.encoder_origin + (double)count * ctrl.cfg.encoder_rad_per_count;
}

static bool plan_in_progress = false; /* this loop() pass plans at rest: the timeouts are extended */

/* `plan END DURATION [regen|dissip]`: in loop(), at rest; the tick goes on servoing. */
static void plan_command(const char *args)
{
    char buf[320];
    char *after_end, *after_duration;
    const char *word;
    double end, duration;
    int profile = EMTRAJ_GLUE_PROFILE_DRIVE;
    emtraj_state_t st;
    bool moving;
    emtraj_glue_plan_t p;
    uint32_t c0, c1;

    /* strtod, not sscanf: no scanf float support needed */
    end = strtod(args, &after_end);
    duration = strtod(after_end, &after_duration);
    word = after_duration;
    while (*word == ' ')
        word++;
    if (after_end == args || after_duration == after_end || (*after_duration != ' ' && *after_duration != '\0')) {
        word = "?";
    } else if (!strcmp(word, "regen")) {
        profile = EMTRAJ_GLUE_PROFILE_REGEN;
    } else if (!strcmp(word, "dissip")) {
        profile = EMTRAJ_GLUE_PROFILE_DISSIP;
    }
    if (*word != '\0' && profile == EMTRAJ_GLUE_PROFILE_DRIVE) {
        reply("# refused: plan END DURATION [regen|dissip] (rad, s)\n");
        return;
    }
    noInterrupts();
    st = emtraj_ctrl_state(&ctrl);
    moving = st == EMTRAJ_STATE_MOVING || st == EMTRAJ_STATE_STOPPING;
    if (!moving) {
        /* planning may take tens of ms: the axis is at rest, so the supervisor waits longer for
         * loop() and the host meanwhile (restored at the end of this pass).  Only then: a
         * refusal while moving keeps the move's timeouts, and is no progress of the host's. */
        safety.cfg.loop_timeout_ticks = PLAN_TIMEOUT_TICKS;
        safety.cfg.host_timeout_ticks = PLAN_TIMEOUT_TICKS;
        plan_in_progress = true;
    }
    interrupts();
    if (moving) {
        reply("# refused: the axis is moving (plan at rest)\n");
        return;
    }
    c0 = ARM_DWT_CYCCNT;
    (void)emtraj_glue_plan(&ctrl, measured_position(), end, duration, profile, &p);
    c1 = ARM_DWT_CYCCNT;
    if (!p.ok) {
        snprintf(buf, sizeof buf, "# refused: %s\n", p.reason);
        reply(buf);
        return;
    }
    snprintf(buf, sizeof buf,
             "# planned %s (%s) %.6f -> %.6f rad in %.4f s: t_min %.4f s, E %.6f J, E_no_regen %.6f J, "
             "%u arcs, %.1f us; go runs it\n",
             p.planner, p.family[0] ? p.family : "-", p.start, p.end, p.duration, p.tmin, p.energy_regen,
             p.energy_no_regen, p.n_arcs, (double)(c1 - c0) * 1e6 / (double)F_CPU_ACTUAL);
    reply(buf);
}

/* `go`: the swap to the planned table and the start, with the tick masked. */
static void go_command(void)
{
    const char *why = "";
    char buf[352];
    double here = measured_position();
    bool ok;
    noInterrupts();
    if (rotor_turning()) {
        why = TURNING_REASON;
        ok = false;
    } else {
        ok = emtraj_glue_go(&ctrl, here, &why) == 0;
    }
    if (ok) {
        emtraj_energy_init(&meter);
        row_head = row_tail = 0;
        rows_dropped = 0;
        tick_count = 0;
        logging = true;
    }
    interrupts();
    if (!ok) {
        snprintf(buf, sizeof buf, "# refused: %s\n", why);
        reply(buf);
        return;
    }
    reply("t,ref_pos,ref_vel,ref_acc,pos,vel,voltage,current,power,state,drive_ref\n");
}

static bool start(void)
{
    bool ok;
    noInterrupts();
    row_head = row_tail = 0;
    rows_dropped = 0;
    tick_count = 0;
    ok = emtraj_ctrl_start(&ctrl) == 0;
    logging = ok;
    interrupts();
    if (ok)
        reply("t,ref_pos,ref_vel,ref_acc,pos,vel,voltage,current,power,state,drive_ref\n");
    return ok;
}

static void command(const char *cmd)
{
    if (!strcmp(cmd, "stop")) {
        noInterrupts();
        drive_off(); /* at once, not at the next tick */
        emtraj_ctrl_stop(&ctrl);
        logging = false;
        interrupts();
        reply("# stopped\n");
    } else if (!strcmp(cmd, "reset")) {
        noInterrupts();
        drive_off();
        emtraj_ctrl_reset(&ctrl);
        logging = false;
        interrupts();
        reply("# reset\n");
    } else if (!strcmp(cmd, "move")) {
        const int st = arm();
        if (st == ARM_TURNING)
            reply("# refused: " TURNING_REASON "\n");
        else if (st != ARM_OK || !start())
            reply("# refused: not idle (stop or reset first)\n");
    } else if (!strcmp(cmd, "arm")) {
        const int st = arm();
        reply(st == ARM_OK ? "# armed\n" : st == ARM_TURNING ? "# refused: " TURNING_REASON "\n" : "# refused: not idle\n");
    } else if (!strcmp(cmd, "start")) {
        if (!start())
            reply("# refused: not armed\n");
    } else if (!strncmp(cmd, "plan", 4) && (cmd[4] == ' ' || cmd[4] == '\0')) {
        plan_command(cmd + 4);
    } else if (!strcmp(cmd, "go")) {
        go_command();
    } else if (!strcmp(cmd, "status")) {
        print_status();
    } else if (!strcmp(cmd, "hello")) {
        print_banner();
    } else if (cmd[0] != '\0') {
        reply("# commands: move arm start plan go stop reset status hello\n");
    }
}

/* ---- Arduino entry points -------------------------------------------------------------- */
void setup()
{
    emtraj_ctrl_config_t cfg;
    emtraj_safety_config_t scfg;
    /* the drive stays inhibited (the pull-down held it so through reset and boot): the latch
     * is written low first, so the pin drives low from the moment it becomes an output, whatever
     * the latch held before (reset clears it; nothing here relies on that) */
    digitalWriteFast(PIN_DRIVE_ENABLE, LOW);
    pinMode(PIN_DRIVE_ENABLE, OUTPUT);
    install_fault_handlers();
    pinMode(PIN_DRIVE_FAULT, INPUT_PULLUP);
    pinMode(PIN_DAC_CS, OUTPUT);
    digitalWriteFast(PIN_DAC_CS, HIGH);
    SPI.begin();
    dac_set(1, DAC_MID_CODE); /* channel B: the stage's zero */
    drive_reference(0.0f);
    Serial.begin(115200); /* USB: the rate is ignored */
#if defined(PIN_ADC_VOLTAGE) || defined(PIN_ADC_CURRENT)
    analogReadResolution(12);
    analogReadAveraging(1);
#endif
    encoder.setInitConfig();
    encoder.init();

    emtraj_glue_config(&cfg);
    if (EMTRAJ_FABS(cfg.period - (emtraj_real)(TICK_US * 1e-6)) > EMTRAJ_R(1e-7))
        cfg.period = EMTRAJ_R(0.0); /* [controller] period differs from the timer: refuse (config fault) */
    /* the controller saturates at [drive] reference_limit and holds its integrator there; a limit
     * past the stage's top (10.235 V at the nominal gain; half a code of rounding allowed) would
     * let the DAC clip where the controller does not see it: refuse (config fault) */
    if (cfg.reference_limit
        > (emtraj_real)(((float)DAC_TOP_CODE + 0.5f - (float)DAC_MID_CODE) * DAC_VOLTS_PER_CODE * DAC_STAGE_GAIN))
        cfg.reference_limit = EMTRAJ_R(0.0);
    emtraj_ctrl_init(&ctrl, &cfg); /* a bad config starts in FAULT: drive off; `status` says config */
    emtraj_glue_move_init(cfg.encoder_rad_per_count); /* the generated move is the default */
    emtraj_energy_init(&meter);
    emtraj_safety_default_config(&scfg);
    emtraj_safety_init(&safety, &scfg);
    safety_cfg = safety.cfg;

    timer.priority(TIMER_PRIORITY);
    if (timer.begin(control_tick, TICK_US))
        watchdog_begin(); /* from now on a tick that stops resets the MCU */
    else
        emtraj_ctrl_trip(&ctrl, EMTRAJ_FAULT_TICK_STALL); /* no timer: never servo; `status` says so */
}

void loop()
{
    static char line[64];
    static size_t len = 0;
    static bool line_too_long = false; /* this line overflowed `line`: it is dropped whole */
    static bool line_unprintable = false; /* this line has a byte outside ASCII 32-126: dropped whole */
    static bool dtr_prev = false;
    static bool host_prev = false; /* the host as the last pass saw it */
    char buf[200];
    bool dtr, host, progress;
    int k;

    /* 1. the inhibit path first: a tick that stopped firing means nobody servos */
    noInterrupts();
    if (emtraj_safety_tick_stalled(&safety, micros()) && emtraj_ctrl_state(&ctrl) != EMTRAJ_STATE_FAULT) {
        drive_off();
        emtraj_ctrl_trip(&ctrl, EMTRAJ_FAULT_TICK_STALL);
        logging = false;
    }
    interrupts();

    /* 2. the host: the banner whenever it opens the port.  It is there while DTR is high and
     *    the bus is not suspended: the core keeps the last DTR when the cable is pulled (a Teensy
     *    powered through VIN runs on), but the bus then idles into suspend within 3 ms, as it
     *    does when the host sleeps.  A line left unfinished when the host comes or goes is
     *    dropped: a terminal sends each key at once, so `move` typed and the terminal closed
     *    before Enter must not run on the next host's first newline. */
    dtr = Serial.dtr();
    host = dtr && !(USB1_PORTSC1 & USB_PORTSC1_SUSP);
    if (dtr && !dtr_prev)
        print_banner();
    if (host != host_prev) {
        len = 0;
        line_too_long = false;
        line_unprintable = false;
    }
    dtr_prev = dtr;
    host_prev = host;

    /* 3. commands (stop and reset act before any streaming), a bounded number of bytes; a
     *    line longer than the buffer is refused whole, never run truncated (its head could be
     *    another valid command: `plan END DURATION` without the profile asked for), and so is
     *    a line with a byte that is not printable text (a NUL would end it early just the same) */
    for (k = 0; k < COMMAND_BYTES_PER_PASS && Serial.available() > 0; k++) {
        int c = Serial.read();
        if (c == '\n' || c == '\r') {
            line[len] = '\0';
            if (line_too_long)
                reply("# refused: line too long (63 bytes at most)\n");
            else if (line_unprintable)
                reply("# refused: a byte that is not printable text (ASCII 32-126)\n");
            else
                command(line);
            len = 0;
            line_too_long = false;
            line_unprintable = false;
        } else if (c < ' ' || c > '~') {
            line_unprintable = true;
        } else if (len + 1 < sizeof line) {
            line[len++] = (char)c;
        } else {
            line_too_long = true;
        }
    }

    /* 4. stream at most ROWS_PER_PASS rows, each only if the USB buffers take it now */
    progress = row_tail == row_head; /* nothing waiting counts as progress */
    for (k = 0; k < ROWS_PER_PASS && row_tail != row_head; k++) {
        row_t r;
        int n;
        noInterrupts();
        r = rows[row_tail];
        interrupts();
        n = snprintf(buf, sizeof buf, "%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%d,%.9g\n", (double)r.t,
                     (double)r.ref_pos, (double)r.ref_vel, (double)r.ref_acc, (double)r.pos, (double)r.vel,
                     (double)r.voltage, (double)r.current, (double)(r.voltage * r.current), (int)r.state,
                     (double)r.drive_ref);
        if (Serial.availableForWrite() < n)
            break; /* the host is behind: try again next pass (the ring drops rows meanwhile) */
        Serial.write(buf);
        noInterrupts();
        row_tail = (row_tail + 1u) % LOG_ROWS;
        interrupts();
        progress = true;
    }

    /* 5. the end of streaming: a second after the move ends (the hold goes on), or a fault */
    {
        emtraj_state_t st;
        bool was_logging;
        noInterrupts();
        st = emtraj_ctrl_state(&ctrl);
        was_logging = logging;
        if (logging && (st == EMTRAJ_STATE_FAULT || st == EMTRAJ_STATE_IDLE
                        || (st == EMTRAJ_STATE_HOLDING
                            && (emtraj_real)tick_count * (emtraj_real)(TICK_US * 1e-6)
                                   > emtraj_glue_duration() + EMTRAJ_R(1.0))))
            logging = false;
        interrupts();
        if (was_logging && !logging)
            print_status();
    }

    /* 6. tell the supervisor this pass happened, and what it saw of the host */
    noInterrupts();
    /* a pass that planned offered the host no rows: not the host's stall */
    emtraj_safety_loop(&safety, host, logging || row_tail != row_head, progress || plan_in_progress);
    if (plan_in_progress) {
        safety.cfg.loop_timeout_ticks = safety_cfg.loop_timeout_ticks;
        safety.cfg.host_timeout_ticks = safety_cfg.host_timeout_ticks;
        plan_in_progress = false;
    }
    interrupts();
}
