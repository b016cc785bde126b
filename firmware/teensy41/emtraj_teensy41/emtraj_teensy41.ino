/*
 * emtraj_teensy41.ino - Teensy 4.1 glue for the emtraj position loop (paper Fig. 8).
 *
 * Thin on purpose: every decision (feed-forward, PID, saturation, state machine,
 * faults, energy) lives in firmware/core and is tested natively; this file only
 * moves numbers between the hardware and core.  Wiring and scaling: README.md.
 *
 *   1 kHz IntervalTimer ISR, NVIC priority 32 (above USB serial and the default 128):
 *     encoder (QuadEncoder, hardware decoder ENC1) -> position, rad
 *     reference = generated trajectory at emtraj_ctrl_ref_time()
 *     drive reference = emtraj_ctrl_step()  -> MCP4822 over SPI -> x10 difference stage
 *                                            -> AMC 25A8 REF+ (+-10 V)
 *     optional ADC samples of armature voltage and current -> energy meter
 *     one log row into a ring buffer
 *   loop(): USB serial commands, and the log rows printed as CSV (same columns as the
 *   simulator's log: t,ref_pos,ref_vel,ref_acc,pos,vel,voltage,current,power,state,drive_ref).
 *
 * USB serial commands (one per line; replies start with '#', so a CSV reader skips them):
 *   move    zero the encoder at the move's start, arm, start; stream the log
 *   arm     zero the encoder, servo on, hold the start
 *   start   start the armed move
 *   stop    servo off (output 0)
 *   reset   clear a latched fault (back to idle)
 *   status  state, fault, energies of the last move
 */
#include <Arduino.h>
#include <IntervalTimer.h>
#include <QuadEncoder.h>
#include <SPI.h>

#include "emtraj_glue.h"

/* ---- pins and scaling (README.md) --------------------------------------------------- */
#define PIN_ENC_A 0          /* ENC1 phase A (XBAR-capable pin) */
#define PIN_ENC_B 1          /* ENC1 phase B */
#define PIN_DAC_CS 10        /* MCP4822 CS; MOSI 11, SCK 13 (SPI), LDAC tied to GND */
#define PIN_DRIVE_INHIBIT 9  /* HIGH: an NPN pulls the AMC 25A8's INHIBIT to ground (README.md) */
#define DAC_SPI_HZ 20000000  /* MCP4822: up to 20 MHz */
#define DAC_MID_CODE 2048    /* channel B holds 1.024 V: the stage's zero */
#define DAC_STAGE_GAIN 10.0f /* V out per V of (A - B): 100k / 10k; calibrate, see README.md */
#define DAC_VOLTS_PER_CODE 0.0005f /* MCP4822 at gain 1x (VDD 3.3 V): 0.5 mV per code */
#define TIMER_PRIORITY 32    /* NVIC: lower is more urgent; USB is 112, default 128 */
#define TICK_US 1000         /* must equal [controller] period */

/* Optional armature voltage / current monitors on the Teensy ADC (0-3.3 V only!).  Leave
 * undefined when the energy is measured by an external DAQ, as in the paper (NI 9215). */
/* #define PIN_ADC_VOLTAGE A0 */
/* #define PIN_ADC_CURRENT A1 */
#define ADC_VOLTAGE_V_PER_COUNT (0.0f) /* from the divider, README.md */
#define ADC_VOLTAGE_OFFSET_COUNTS (2048.0f)
#define ADC_CURRENT_A_PER_COUNT (0.0f) /* from the current monitor's scaling, README.md */
#define ADC_CURRENT_OFFSET_COUNTS (2048.0f)

/* ---- state -------------------------------------------------------------------------- */
static QuadEncoder encoder(1, PIN_ENC_A, PIN_ENC_B, 0);
static IntervalTimer timer;
static emtraj_ctrl_t ctrl;
static emtraj_energy_t meter;
static volatile uint32_t tick_count = 0;
static volatile bool logging = false;
static int32_t count_prev = 0;

typedef struct {
    float t, ref_pos, ref_vel, ref_acc, pos, vel, voltage, current, drive_ref;
    uint8_t state;
} row_t;
#define LOG_ROWS 1024 /* about 1 s of rows: loop() drains it far faster */
static row_t rows[LOG_ROWS];
static volatile uint32_t row_head = 0, row_tail = 0, rows_dropped = 0;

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
    if (code > 4095)
        code = 4095;
    dac_write((uint16_t)((channel ? 0x8000u : 0u) | 0x2000u | 0x1000u | (uint16_t)code));
}

static void drive_reference(float volts)
{
    float code = (float)DAC_MID_CODE + volts / (DAC_STAGE_GAIN * DAC_VOLTS_PER_CODE);
    dac_set(0, (int32_t)lroundf(code));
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
    const int32_t count = encoder.read();
    const emtraj_real pos = emtraj_glue_start() + (emtraj_real)count * emtraj_glue_rad_per_count();
    const emtraj_real t = emtraj_ctrl_ref_time(&ctrl);
    emtraj_ref_t ref;
    emtraj_real out;
    float v, i;

    emtraj_glue_eval(t, &ref);
    out = emtraj_ctrl_step(&ctrl, &ref, pos);
    drive_reference(out);

    v = read_voltage();
    i = read_current();
    emtraj_energy_add(&meter, v, i, (emtraj_real)(TICK_US * 1e-6f)); /* NaN samples are ignored */

    if (logging) {
        const uint32_t next = (row_head + 1u) % LOG_ROWS;
        if (next == row_tail) {
            rows_dropped++;
        } else {
            row_t *r = &rows[row_head];
            r->t = (float)tick_count * (TICK_US * 1e-6f);
            r->ref_pos = ref.pos;
            r->ref_vel = ref.vel;
            r->ref_acc = ref.acc;
            r->pos = pos;
            r->vel = (float)(count - count_prev) * emtraj_glue_rad_per_count() / (TICK_US * 1e-6f);
            r->voltage = v;
            r->current = i;
            r->drive_ref = out;
            r->state = (uint8_t)emtraj_ctrl_state(&ctrl);
            row_head = next;
        }
        tick_count++;
    }
    count_prev = count;
}

/* ---- commands ------------------------------------------------------------------------- */
static void print_status(void)
{
    Serial.printf("# state %s fault %s t %.4f s E %.6f J E_no_regen %.6f J rows_dropped %lu\n",
                  emtraj_state_name(emtraj_ctrl_state(&ctrl)), emtraj_fault_name(emtraj_ctrl_fault(&ctrl)),
                  (double)emtraj_ctrl_ref_time(&ctrl), (double)emtraj_energy_regen(&meter),
                  (double)emtraj_energy_no_regen(&meter), (unsigned long)rows_dropped);
}

static bool arm(void)
{
    bool ok;
    noInterrupts();
    encoder.write(0); /* the move's start is here */
    count_prev = 0;
    emtraj_energy_init(&meter);
    ok = emtraj_ctrl_arm(&ctrl, emtraj_glue_duration()) == 0;
    interrupts();
    return ok;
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
        Serial.print("t,ref_pos,ref_vel,ref_acc,pos,vel,voltage,current,power,state,drive_ref\n");
    return ok;
}

static void command(const char *cmd)
{
    if (!strcmp(cmd, "move")) {
        if (!arm() || !start())
            Serial.println("# refused: not idle (stop or reset first)");
    } else if (!strcmp(cmd, "arm")) {
        Serial.println(arm() ? "# armed" : "# refused: not idle");
    } else if (!strcmp(cmd, "start")) {
        if (!start())
            Serial.println("# refused: not armed");
    } else if (!strcmp(cmd, "stop")) {
        noInterrupts();
        emtraj_ctrl_stop(&ctrl);
        logging = false;
        interrupts();
        Serial.println("# stopped");
    } else if (!strcmp(cmd, "reset")) {
        noInterrupts();
        emtraj_ctrl_reset(&ctrl);
        logging = false;
        interrupts();
        Serial.println("# reset");
    } else if (!strcmp(cmd, "status")) {
        print_status();
    } else if (cmd[0] != '\0') {
        Serial.println("# commands: move arm start stop reset status");
    }
}

/* ---- Arduino entry points -------------------------------------------------------------- */
void setup()
{
    emtraj_ctrl_config_t cfg;
    Serial.begin(115200); /* USB: the rate is ignored */
    pinMode(PIN_DAC_CS, OUTPUT);
    digitalWriteFast(PIN_DAC_CS, HIGH);
    pinMode(PIN_DRIVE_INHIBIT, OUTPUT);
    digitalWriteFast(PIN_DRIVE_INHIBIT, HIGH); /* drive inhibited until the DAC sits at 0 V */
    SPI.begin();
    dac_set(1, DAC_MID_CODE); /* channel B: the stage's zero */
    drive_reference(0.0f);
#if defined(PIN_ADC_VOLTAGE) || defined(PIN_ADC_CURRENT)
    analogReadResolution(12);
    analogReadAveraging(1);
#endif
    encoder.setInitConfig();
    encoder.init();

    emtraj_glue_config(&cfg);
    if (fabsf(cfg.period - TICK_US * 1e-6f) > 1e-7f)
        cfg.period = 0.0f; /* [controller] period differs from the timer: refuse (config fault) */
    if (emtraj_ctrl_init(&ctrl, &cfg) != 0)
        Serial.println("# error: the controller config is invalid (emtraj_ctrl_check_config; is [controller] "
                       "period = TICK_US?): the output stays at 0 V");
    emtraj_energy_init(&meter);
    digitalWriteFast(PIN_DRIVE_INHIBIT, LOW);

    timer.priority(TIMER_PRIORITY);
    if (!timer.begin(control_tick, TICK_US))
        Serial.println("# error: no IntervalTimer available");
    Serial.printf("# emtraj Teensy 4.1: %s move, tf %.4f s; commands: move arm start stop reset status\n",
                  emtraj_glue_planner(), (double)emtraj_glue_duration());
}

void loop()
{
    static char line[32];
    static size_t len = 0;
    char buf[200];
    while (Serial.available() > 0) {
        int c = Serial.read();
        if (c == '\n' || c == '\r') {
            line[len] = '\0';
            command(line);
            len = 0;
        } else if (len + 1 < sizeof line) {
            line[len++] = (char)c;
        }
    }
    while (row_tail != row_head) {
        row_t r;
        noInterrupts();
        r = rows[row_tail];
        row_tail = (row_tail + 1u) % LOG_ROWS;
        interrupts();
        snprintf(buf, sizeof buf, "%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%d,%.9g\n", (double)r.t,
                 (double)r.ref_pos, (double)r.ref_vel, (double)r.ref_acc, (double)r.pos, (double)r.vel,
                 (double)r.voltage, (double)r.current, (double)(r.voltage * r.current), (int)r.state,
                 (double)r.drive_ref);
        Serial.write(buf);
    }
    /* stop streaming a second after the move ends (the hold goes on) */
    if (logging && emtraj_ctrl_state(&ctrl) != EMTRAJ_STATE_MOVING
        && tick_count * (TICK_US * 1e-6f) > emtraj_glue_duration() + 1.0f) {
        logging = false;
        print_status();
    }
    /* a latched fault also inhibits the drive (core already outputs 0 V); reset re-enables it */
    if (emtraj_ctrl_state(&ctrl) == EMTRAJ_STATE_FAULT) {
        digitalWriteFast(PIN_DRIVE_INHIBIT, HIGH);
        if (logging) {
            logging = false;
            print_status();
        }
    } else {
        digitalWriteFast(PIN_DRIVE_INHIBIT, LOW);
    }
}
