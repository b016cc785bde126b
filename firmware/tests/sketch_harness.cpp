/*
 * sketch_harness.cpp - runs the Teensy sketch (firmware/teensy41/emtraj_teensy41.ino)
 * natively: it implements the declaration-only stubs of firmware/tests/arduino_stubs/ and
 * closes the loop around the sketch with the simulated plant (firmware/sim/emtraj_plant).
 *
 *   sketch_harness SCENARIO       exit 0 if every check of the scenario holds
 *
 * The harness plays the hardware: a 1 kHz tick that calls the sketch's IntervalTimer
 * callback, five loop() passes per millisecond, the MCP4822 (channel A code -> drive
 * reference through the x10 stage), the AMC 25A8 (enable pin 9, fault output on pin 2; an
 * inhibited drive is modelled as 0 V), the quadrature decoder (the plant's count), the USB
 * host (DTR, a reading speed, typed commands) and the RTWDOG (feeds counted).  The
 * scenarios are the situations of the issue: boot, a move with a good host, a host that stops
 * reading, a USB loss, a drive fault, `stop`, a loop() stall, a tick stall, a slow host, a
 * crash, and the banner when the host opens the port; and the on-target planner's commands:
 * `plan` and `go` in sequence, refused plans, and plan/go while the axis moves.
 */
#include <Arduino.h>
#include <IntervalTimer.h>
#include <QuadEncoder.h>
#include <SPI.h>

#include <stdarg.h>
#include <stdlib.h>

#include <string>

#include "emtraj_params.h" /* EMTRAJ_MOVE_END: where the generated move ends */
#include "emtraj_plan.h"
#include "emtraj_plant.h"

/* ---- the rig ---------------------------------------------------------------------------- */
static const double TICK_S = 1e-3;
static const double CODE_V = 0.0005 * 10.0; /* V of drive reference per DAC code (x10 stage) */

static uint8_t pin_level[64], pin_mode[64];
static uint32_t micros_now = 0;
static uint32_t cycles = 0;
static void (*tick_fn)() = nullptr;
static uint16_t dac_code[2] = {0, 0};
static emtraj_plant_t plant;
static int64_t enc_offset = 0;
static std::string host_in, host_out;
static int host_capacity = 1 << 20; /* bytes the USB buffers take now */
static int host_rate = 1 << 20;     /* bytes the host reads per ms */
static bool host_dtr = true;
static uint32_t feeds = 0, wdog_unlocks = 0;
static bool fault_handler_ran = false;

volatile uint32_t F_CPU_ACTUAL = 600000000u;
volatile uint32_t GPIO7_DR_CLEAR = 0;
volatile uint32_t USB1_PORTSC1 = 0; /* USB_PORTSC1_SUSP: the harness's cable is out */
volatile emtraj_stub_reg32 ARM_DWT_CYCCNT = {0}, CCM_CCGR5 = {0};
volatile emtraj_stub_reg32 WDOG3_CS = {WDOG_CS_CMD32EN}, WDOG3_CNT = {0}, WDOG3_TOVAL = {0}, WDOG3_WIN = {0};
extern "C" {
void (*volatile _VectorsRam[NVIC_NUM_INTERRUPTS + 16])(void);
}
extern "C" void unused_interrupt_vector(void) { fault_handler_ran = true; }
/* the core's own handlers, as its startup leaves them before setup(): PendSV, SysTick, USB, and
 * the temperature panic (tempmon.c: its handler calls the crash handler) */
static void core_pendsv_isr(void) {}
static void core_systick_isr(void) {}
static void core_usb_isr(void) {}
static void core_panic_temp_isr(void) { unused_interrupt_vector(); }
static const int IRQ_USB1_VECTOR = 16 + 113;

/* The RAM vector table as the Teensy 4 core's startup fills it: every entry its crash handler,
 * then the handlers it installs itself. */
static void core_vectors(void)
{
    int v;
    for (v = 0; v < NVIC_NUM_INTERRUPTS + 16; v++)
        _VectorsRam[v] = unused_interrupt_vector;
    _VectorsRam[14] = core_pendsv_isr;
    _VectorsRam[15] = core_systick_isr;
    _VectorsRam[IRQ_USB1_VECTOR] = core_usb_isr;
    _VectorsRam[16 + IRQ_TEMPERATURE_PANIC] = core_panic_temp_isr;
}

void emtraj_stub_reg32::operator=(uint32_t v) volatile
{
    if (this == &WDOG3_CNT) {
        if (v == 0xB480A602u)
            feeds++;
        if (v == 0xD928C520u)
            wdog_unlocks++;
    }
    if (this == &WDOG3_CS)
        v |= WDOG_CS_ULK | WDOG_CS_RCS; /* always ready, unlocked and reconfigured at once */
    value = v;
}
void emtraj_stub_reg32::operator|=(uint32_t v) volatile { value = value | v; }
emtraj_stub_reg32::operator uint32_t() const volatile
{
    if (this == &ARM_DWT_CYCCNT)
        return cycles += 600u; /* 1 us per read */
    if (this == &WDOG3_CS)
        return value | WDOG_CS_ULK | WDOG_CS_RCS;
    return value;
}

/* A GPIO: the output latch drives the pin once it is an output; before that the pin is an
 * input held by the board (the enable's pull-down).  enable_rises counts the enable pin (9)
 * going high, whether by a write or by becoming an output with a high latch. */
static uint8_t pin_latch[64];
static uint32_t enable_rises = 0;
static void pin_drive(uint8_t pin, uint8_t level)
{
    if (pin == 9 && level && !pin_level[pin])
        enable_rises++;
    pin_level[pin] = level;
}
void pinMode(uint8_t pin, uint8_t mode)
{
    pin_mode[pin] = mode;
    if (mode == OUTPUT)
        pin_drive(pin, pin_latch[pin]);
}
void digitalWriteFast(uint8_t pin, uint8_t value)
{
    pin_latch[pin] = value;
    if (pin_mode[pin] == OUTPUT)
        pin_drive(pin, value);
}
uint8_t digitalReadFast(uint8_t pin) { return pin_level[pin]; }
int analogRead(uint8_t) { return 2048; }
void analogReadResolution(unsigned int) {}
void analogReadAveraging(unsigned int) {}
void noInterrupts(void) {}
void interrupts(void) {}
void __disable_irq(void) {}
void __enable_irq(void) {}
uint32_t micros(void) { return micros_now; }

bool IntervalTimer::begin(void (*funct)(), unsigned int) { tick_fn = funct; return true; }
void IntervalTimer::end() { tick_fn = nullptr; }
void IntervalTimer::priority(uint8_t) {}

QuadEncoder::QuadEncoder(uint8_t, uint8_t, uint8_t, uint8_t, uint8_t, uint8_t, uint8_t) {}
void QuadEncoder::setInitConfig() {}
void QuadEncoder::init() {}
/* the decoder's count: as wired, frozen at its last value (a broken wire), or counting backwards
 * (A and B swapped) */
enum { ENC_OK, ENC_STUCK, ENC_REVERSED };
static int enc_mode = ENC_OK;
static int32_t enc_stuck_at = 0;
int32_t QuadEncoder::read()
{
    const int32_t n = (int32_t)(emtraj_plant_encoder_counts(&plant) - enc_offset);
    if (enc_mode == ENC_STUCK)
        return enc_stuck_at;
    enc_stuck_at = n;
    return enc_mode == ENC_REVERSED ? -n : n;
}
void QuadEncoder::write(uint32_t value) { enc_offset = emtraj_plant_encoder_counts(&plant) - (int32_t)value; }

SPISettings::SPISettings(uint32_t, uint8_t, uint8_t) {}
void SPIClass::begin() {}
void SPIClass::beginTransaction(SPISettings) {}
uint16_t SPIClass::transfer16(uint16_t data)
{
    dac_code[(data & 0x8000u) ? 1 : 0] = data & 0x0FFFu;
    return 0;
}
void SPIClass::endTransaction(void) {}
SPIClass SPI;

void usb_serial_class::begin(long) {}
int usb_serial_class::available(void) { return (int)host_in.size(); }
int usb_serial_class::read(void)
{
    int c;
    if (host_in.empty())
        return -1;
    c = (unsigned char)host_in[0];
    host_in.erase(0, 1);
    return c;
}
int usb_serial_class::availableForWrite(void) { return host_capacity; }
uint8_t usb_serial_class::dtr(void) { return host_dtr; }
size_t usb_serial_class::write(const char *s)
{
    const size_t n = strlen(s);
    host_out += s;
    host_capacity -= (int)n; /* a write past the capacity would have blocked: checked below */
    return n;
}
size_t usb_serial_class::print(const char *s) { return write(s); }
size_t usb_serial_class::println(const char *s) { return write(s) + write("\n"); }
int usb_serial_class::printf(const char *format, ...)
{
    char buf[512];
    va_list ap;
    va_start(ap, format);
    vsnprintf(buf, sizeof buf, format, ap);
    va_end(ap);
    return (int)write(buf);
}
usb_serial_class Serial;

void setup();
void loop();

/* ---- running it ------------------------------------------------------------------------- */
static int failures = 0;
#define CHECK(cond)                                                                           \
    do {                                                                                      \
        if (!(cond)) {                                                                        \
            fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #cond);          \
            failures++;                                                                       \
        }                                                                                     \
    } while (0)

static const int PIN_ENABLE = 9, PIN_FAULT = 2;
static bool loop_runs = true, tick_runs = true;
static int max_overdraw = 0; /* bytes written beyond what the USB buffers took */
static uint32_t ticks_enabled = 0;
/* rad/s, the rotor's speed when the enable last fell (-1: it has not): an inhibited drive is
 * modelled as 0 V, which brakes the rotor in a few tau_m, so the speed after the fact cannot
 * tell a controlled stop from a drive cut at speed (a real inhibited bridge lets it coast) */
static double omega_at_off = -1.0;
static uint8_t enable_seen = 0;

static void watch_enable(void)
{
    if (enable_seen && !pin_level[PIN_ENABLE])
        omega_at_off = fabs(plant.omega);
    enable_seen = pin_level[PIN_ENABLE];
}

static double drive_volts(void) { return ((double)dac_code[0] - 2048.0) * CODE_V; }

/* the tick (if it runs) and the plant under the drive for one millisecond */
static void tick_and_plant(void)
{
    int s;
    if (tick_runs && tick_fn)
        tick_fn();
    watch_enable();
    if (pin_level[PIN_ENABLE])
        ticks_enabled++;
    emtraj_plant_set_reference(&plant, pin_level[PIN_ENABLE] ? drive_volts() : 0.0);
    for (s = 0; s < 10; s++)
        emtraj_plant_step(&plant);
}

/* the host reads: the buffers drain at its rate, up to the four 2 KiB USB buffers */
static void host_reads(void)
{
    host_capacity += host_rate;
    if (host_capacity > 6144)
        host_capacity = 6144;
}

/* one millisecond: the tick and the plant, five loop() passes, the host */
static void run_ms(void)
{
    int s;
    tick_and_plant();
    for (s = 0; s < 5; s++) {
        micros_now += 200u;
        if (loop_runs)
            loop();
        watch_enable();
        if (host_capacity < 0 && -host_capacity > max_overdraw)
            max_overdraw = -host_capacity;
    }
    host_reads();
}

/* ---- the planner as the target runs it ---------------------------------------------------
 * On the Teensy, loop() plans while the tick goes on preempting it.  The harness links the
 * sketch with -Wl,--wrap=emtraj_plan: the wrapper lets plan_ms milliseconds of ticks, plant
 * and host pass inside the call (no loop() pass: loop() is the one planning), then plans, and
 * with plan_poison set puts a NaN into the middle arc of the output (a planner bug). */
static long plan_ms = 0;
static bool plan_poison = false;
static long plans_called = 0;

extern "C" int __real_emtraj_plan(const emtraj_plan_motor_t *motor, const emtraj_plan_limits_t *limits,
                                  const emtraj_plan_move_t *move, int profile, const emtraj_plan_options_t *opt,
                                  emtraj_plan_workspace_t *ws, emtraj_plan_arc_t *arcs, uint32_t capacity,
                                  emtraj_plan_result_t *res);
extern "C" int __wrap_emtraj_plan(const emtraj_plan_motor_t *motor, const emtraj_plan_limits_t *limits,
                                  const emtraj_plan_move_t *move, int profile, const emtraj_plan_options_t *opt,
                                  emtraj_plan_workspace_t *ws, emtraj_plan_arc_t *arcs, uint32_t capacity,
                                  emtraj_plan_result_t *res)
{
    long k;
    int st;
    plans_called++;
    for (k = 0; k < plan_ms; k++) {
        tick_and_plant();
        micros_now += 1000u;
        host_reads();
    }
    st = __real_emtraj_plan(motor, limits, move, profile, opt, ws, arcs, capacity, res);
    if (plan_poison && st == EMTRAJ_PLAN_OK)
        arcs[res->n_arcs / 2u].a = NAN;
    return st;
}

static void run_for(double seconds)
{
    long n = (long)(seconds / TICK_S + 0.5), k;
    for (k = 0; k < n; k++)
        run_ms();
}

static void type(const char *line) { host_in += line; }

/* the last "# state S fault F" of the output */
static std::string last_status(void)
{
    size_t at = host_out.rfind("# state ");
    if (at == std::string::npos)
        return "";
    return host_out.substr(at, host_out.find('\n', at) - at);
}

/* the last "# ..." reply line that starts with `prefix` ("" if none) */
static std::string last_reply(const char *prefix)
{
    size_t at = host_out.rfind(prefix);
    if (at == std::string::npos)
        return "";
    return host_out.substr(at, host_out.find('\n', at) - at);
}

static bool status_is(const char *state, const char *fault)
{
    char want[96];
    snprintf(want, sizeof want, "# state %s fault %s ", state, fault);
    return last_status().compare(0, strlen(want), want) == 0;
}

static long rows_out(void)
{
    long n = 0;
    size_t at = 0;
    while ((at = host_out.find('\n', at)) != std::string::npos) {
        at++;
        if (at < host_out.size() && host_out[at] >= '0' && host_out[at] <= '9')
            n++;
    }
    return n;
}

static void boot(void)
{
    emtraj_plant_params_t pp;
    pp.inertia = 2.08e-6;
    pp.viscous_friction = 3.37e-7;
    pp.coulomb_torque = 7.03e-5;
    pp.gravity_torque = 0.0;
    pp.resistance = 53.9;
    pp.torque_constant = 5.18e-2;
    pp.inductance = 1e-3;
    pp.drive_gain = 2.4;
    pp.supply_voltage = 24.0;
    pp.reference_lsb = 0.0;
    pp.counts_per_rev = 4096u;
    pp.voltage_noise = 0.0;
    pp.current_noise = 0.0;
    pp.dt = 1e-4;
    if (emtraj_plant_init(&plant, &pp, 0.0, 3u) != 0)
        abort();
    /* the enable's latch left high (reset clears it, but setup() must not rely on that); the
     * pin itself is an input, held low by the pull-down */
    pin_latch[PIN_ENABLE] = 1;
    pin_level[PIN_ENABLE] = 0;
    pin_level[PIN_FAULT] = 0;
    core_vectors();
    setup();
}

static void status_now(void)
{
    type("status\n");
    run_ms();
}

/* ---- scenarios -------------------------------------------------------------------------- */
static void scenario_boot(void)
{
    int v;
    boot();
    CHECK(pin_mode[PIN_ENABLE] == OUTPUT && pin_level[PIN_ENABLE] == LOW);
    CHECK(enable_rises == 0); /* never high, not even for an instruction, during setup() */
    CHECK(pin_mode[PIN_FAULT] == INPUT_PULLUP);
    CHECK(dac_code[0] == 2048 && dac_code[1] == 2048); /* 0 V, and the stage's zero */
    for (v = 3; v <= 6; v++)
        CHECK(_VectorsRam[v] != nullptr);
    CHECK(wdog_unlocks == 1 && (WDOG3_CS.value & WDOG_CS_EN) && WDOG3_TOVAL.value == 640u);
    CHECK((WDOG3_CS.value & (1u << 5)) == 0); /* UPDATE clear: locked until reset */
    run_for(1.0);
    CHECK(ticks_enabled == 0); /* IDLE inhibits */
    CHECK(feeds == 1000u);     /* one feed per tick */
    status_now();
    CHECK(status_is("idle", "none"));
}

static void scenario_move(void)
{
    boot();
    type("move\n");
    run_for(0.005);
    CHECK(pin_level[PIN_ENABLE] == HIGH);
    run_for(3.5); /* tf 2.3 s, streaming ends 1 s later */
    CHECK(pin_level[PIN_ENABLE] == HIGH); /* holding */
    status_now();
    CHECK(status_is("holding", "none"));
    CHECK(last_status().find("rows_dropped 0 ") != std::string::npos);
    /* the window [0, tf + 0.1 s], closed; nothing metered without the ADC (NaN samples) */
    CHECK(last_status().find("window 2.4000 s (closed) metered 0.0000 s") != std::string::npos);
    CHECK(rows_out() > 3290 && rows_out() < 3310);
    CHECK(fabs(plant.theta - (double)EMTRAJ_MOVE_END) < 0.01);
    CHECK(max_overdraw == 0);
    type("stop\n");
    run_ms();
    CHECK(pin_level[PIN_ENABLE] == LOW && dac_code[0] == 2048);
}

static void scenario_host_stops_reading(void)
{
    boot();
    type("move\n");
    run_for(1.0);
    host_rate = 0; /* the host stops reading mid-move, at full speed */
    run_for(0.2);
    CHECK(pin_level[PIN_ENABLE] == HIGH); /* still moving: 0.25 s of grace */
    run_for(1.0);                          /* then a ramp from 130 rad/s at 350 rad/s^2: 0.37 s */
    CHECK(pin_level[PIN_ENABLE] == LOW && dac_code[0] == 2048);
    CHECK(omega_at_off >= 0.0 && omega_at_off < 1.0); /* at rest when the drive went off */
    CHECK(max_overdraw == 0);       /* and nothing ever blocked */
    host_rate = 1 << 20; /* the host reads again: the log drains, then the status */
    run_for(0.1);
    status_now();
    CHECK(status_is("fault", "host_stalled"));
}

/* The cable is pulled from a Teensy powered through VIN while it holds after a move: the core
 * keeps the last DTR, but the bus idles into suspend; the hold is a lost host's too. */
static void scenario_cable_pulled(void)
{
    boot();
    type("move\n");
    run_for(3.5); /* holding, the stream ended */
    status_now();
    CHECK(status_is("holding", "none"));
    USB1_PORTSC1 = USB_PORTSC1_SUSP; /* DTR stays high */
    host_rate = 0;
    run_for(0.01);
    CHECK(pin_level[PIN_ENABLE] == LOW && dac_code[0] == 2048);
    USB1_PORTSC1 = 0; /* plugged in again */
    host_rate = 1 << 20;
    status_now();
    CHECK(status_is("fault", "host_lost"));
}

/* `stop` lets the rotor coast; `move` (or `plan` and `go`) from idle while it still turns is
 * refused instead of grabbing it at speed (a full-voltage brake, then a following-error trip). */
static void scenario_start_while_turning(void)
{
    uint32_t rises;
    boot();
    type("move\n");
    run_for(1.0); /* at speed */
    type("stop\nmove\n");
    run_ms();
    CHECK(last_reply("# refused").find("# refused: the rotor is turning") == 0);
    type("plan 300 3 regen\ngo\n");
    run_ms();
    CHECK(last_reply("# planned").find("# planned regenerative (") == 0);
    CHECK(last_reply("# refused").find("# refused: the rotor is turning") == 0);
    rises = enable_rises;
    run_for(0.05);
    CHECK(enable_rises == rises && pin_level[PIN_ENABLE] == LOW);
    status_now();
    CHECK(status_is("idle", "none"));
    run_for(2.0); /* at rest again: both run */
    CHECK(fabs(plant.omega) < 1e-9);
    type("move\n");
    run_for(0.01);
    CHECK(pin_level[PIN_ENABLE] == HIGH);
    status_now();
    CHECK(status_is("moving", "none"));
}

static void scenario_usb_loss(void)
{
    boot();
    type("move\n");
    run_for(1.0);
    host_dtr = false;
    run_for(0.002);
    CHECK(pin_level[PIN_ENABLE] == HIGH); /* ramping down, servoed */
    run_for(1.0);
    CHECK(pin_level[PIN_ENABLE] == LOW);
    CHECK(omega_at_off >= 0.0 && omega_at_off < 1.0);
    host_dtr = true;
    status_now();
    CHECK(status_is("fault", "host_lost"));
    type("reset\n");
    run_ms();
    CHECK(status_is("fault", "host_lost")); /* (the status line is the old one) */
    status_now();
    CHECK(status_is("idle", "none"));
}

static void scenario_drive_fault(void)
{
    boot();
    type("move\n");
    run_for(0.5);
    pin_level[PIN_FAULT] = HIGH;
    run_for(0.002);
    CHECK(pin_level[PIN_ENABLE] == HIGH); /* 2 ticks: debounced */
    run_ms();
    CHECK(pin_level[PIN_ENABLE] == LOW && dac_code[0] == 2048); /* the 3rd tick: off at once */
    status_now();
    CHECK(status_is("fault", "drive_fault"));
    CHECK(last_status().find("drive_fault_in 1") != std::string::npos);
}

static void scenario_stop(void)
{
    boot();
    type("move\n");
    run_for(1.0);
    CHECK(pin_level[PIN_ENABLE] == HIGH);
    type("stop\n");
    micros_now += 100u;
    loop(); /* the command alone, between two ticks */
    CHECK(pin_level[PIN_ENABLE] == LOW && dac_code[0] == 2048);
    run_for(0.1);
    CHECK(ticks_enabled < 1005u); /* stayed off */
    status_now();
    CHECK(status_is("idle", "none"));
}

static void scenario_loop_stall(void)
{
    boot();
    type("move\n");
    run_for(1.0);
    loop_runs = false; /* loop() hangs: the tick goes on */
    run_for(1.0);
    CHECK(pin_level[PIN_ENABLE] == LOW);
    CHECK(omega_at_off >= 0.0 && omega_at_off < 1.0);
    loop_runs = true;
    status_now();
    CHECK(status_is("fault", "loop_stall"));
}

static void scenario_tick_stall(void)
{
    uint32_t fed;
    boot();
    type("move\n");
    run_for(1.0);
    fed = feeds;
    tick_runs = false; /* the timer stops: loop() notices within 5 ms */
    run_for(0.006);
    CHECK(pin_level[PIN_ENABLE] == LOW && dac_code[0] == 2048);
    CHECK(feeds == fed); /* and the RTWDOG starves: a reset, drive still off */
    status_now();
    CHECK(status_is("fault", "tick_stall"));
}

static void scenario_slow_host(void)
{
    boot();
    host_rate = 40; /* 40 kB/s: a third of the stream */
    type("move\n");
    run_for(3.5);
    host_rate = 1 << 20;
    run_for(0.1);
    status_now();
    CHECK(status_is("holding", "none")); /* rows dropped, but the move ran */
    CHECK(last_status().find("rows_dropped 0 ") == std::string::npos);
    CHECK(max_overdraw == 0);
    type("stop\n"); /* and a command still gets through at once */
    run_ms();
    CHECK(pin_level[PIN_ENABLE] == LOW);
}

/* Every way into the core's crash handler inhibits the drive first: the faults, NMI, an
 * interrupt that nobody claimed, and the temperature panic; the core's own handlers stay. */
static void scenario_crash(void)
{
    static const int vectors[] = {3, 4, 5, 6, 2, 16 + 20, 16 + IRQ_TEMPERATURE_PANIC, NVIC_NUM_INTERRUPTS + 15};
    size_t k;
    boot();
    type("move\n");
    run_for(0.5);
    for (k = 0; k < sizeof vectors / sizeof vectors[0]; k++) {
        GPIO7_DR_CLEAR = 0;
        fault_handler_ran = false;
        _VectorsRam[vectors[k]](); /* a HardFault, ..., an unclaimed IRQ, the panic */
        if (GPIO7_DR_CLEAR != (1u << 11)) /* pin 9's bit in the clear register, first */
            fprintf(stderr, "vector %d: the enable was not cleared\n", vectors[k]);
        CHECK(GPIO7_DR_CLEAR == (1u << 11));
        CHECK(fault_handler_ran); /* then the core's handler */
    }
    CHECK(_VectorsRam[14] == core_pendsv_isr && _VectorsRam[15] == core_systick_isr);
    CHECK(_VectorsRam[IRQ_USB1_VECTOR] == core_usb_isr);
}

static void scenario_banner(void)
{
    host_dtr = false;
    boot();
    run_for(0.1);
    CHECK(host_out.find("# emtraj Teensy 4.1") == std::string::npos);
    host_dtr = true; /* the host opens the port */
    run_for(0.01);
    CHECK(host_out.find("# emtraj Teensy 4.1") != std::string::npos);
    CHECK(host_out.find("core in float, state idle fault none") != std::string::npos);
    host_out.clear();
    type("hello\n");
    run_ms();
    CHECK(host_out.find("# emtraj Teensy 4.1") != std::string::npos);
}

static void scenario_plan_go(void)
{
    boot();
    /* idle: the plan starts at the encoder's position, the move's start */
    type("plan 100 1.5 dissip\n");
    run_ms();
    CHECK(last_reply("# planned").find("# planned dissipative (") == 0);
    CHECK(last_reply("# planned").find(" 0.000000 -> 100.000000 rad in 1.5000 s: t_min 1.1844 s") != std::string::npos);
    CHECK(last_reply("# planned").find(" us; go runs it") != std::string::npos);
    CHECK(pin_level[PIN_ENABLE] == LOW); /* planning changed nothing: still idle */
    type("go\n");
    run_for(0.005);
    CHECK(pin_level[PIN_ENABLE] == HIGH);
    run_for(2.7); /* tf 1.5 s, streaming ends 1 s later */
    status_now();
    CHECK(status_is("holding", "none"));
    CHECK(last_status().find("window 1.6000 s (closed)") != std::string::npos);
    CHECK(fabs(plant.theta - 100.0) < 0.01);
    /* holding: the next plan starts where this one ended, the axis keeps holding */
    type("plan -20 2 regen\n");
    run_ms();
    CHECK(last_reply("# planned").find("# planned regenerative (") == 0);
    CHECK(last_reply("# planned").find(" 100.000000 -> -20.000000 rad in 2.0000 s") != std::string::npos);
    CHECK(pin_level[PIN_ENABLE] == HIGH);
    type("go\n");
    run_for(3.2);
    status_now();
    CHECK(status_is("holding", "none"));
    CHECK(fabs(plant.theta + 20.0) < 0.01);
    CHECK(max_overdraw == 0);
    /* the generated move again, after a stop: from here */
    type("stop\n");
    run_ms();
    type("move\n");
    run_for(3.5);
    CHECK(fabs(plant.theta - (-20.0 + (double)EMTRAJ_MOVE_END)) < 0.01);
}

static void scenario_plan_refused(void)
{
    boot();
    type("plan 100 1.5\n"); /* the drive's optimum (dissipative on the lab axis) */
    run_ms();
    type("go\n");
    run_for(2.7);
    type("plan 300 0.5\n"); /* infeasible: refused with the planner's reason */
    run_ms();
    CHECK(last_reply("# refused").find("# refused: move duration 0.5 s is at or below t_min") == 0);
    type("plan 300\n");
    run_ms();
    CHECK(last_reply("# refused") == "# refused: plan END DURATION [regen|dissip] (rad, s)");
    type("plan 300 2 fast\n");
    run_ms();
    CHECK(last_reply("# refused") == "# refused: plan END DURATION [regen|dissip] (rad, s)");
    type("go\n"); /* the refused plan dropped the one before it: nothing to run */
    run_ms();
    CHECK(last_reply("# refused").find("# refused: no move planned") == 0);
    run_for(0.5);
    status_now();
    CHECK(status_is("holding", "none")); /* still holding, no fault */
    CHECK(pin_level[PIN_ENABLE] == HIGH);
    CHECK(fabs(plant.theta - 100.0) < 0.01);
}

static void scenario_plan_while_moving(void)
{
    boot();
    type("move\n");
    run_for(0.5);
    type("plan 10 1\n");
    run_ms();
    CHECK(last_reply("# refused") == "# refused: the axis is moving (plan at rest)");
    type("go\n");
    run_ms();
    CHECK(last_reply("# refused").find("# refused: the axis is moving") == 0);
    run_for(3.0); /* the move went on to its end */
    status_now();
    CHECK(status_is("holding", "none"));
    CHECK(fabs(plant.theta - (double)EMTRAJ_MOVE_END) < 0.01);
}

/* A command line longer than the sketch's line buffer is refused whole: a truncated line must
 * never run as another command (here the default profile instead of the one asked for). */
static void scenario_long_line(void)
{
    std::string line = "plan 100 1.5";
    boot();
    line.append(60, ' ');
    line += "regen\n";
    type(line.c_str());
    run_for(0.002);
    CHECK(last_reply("# planned") == "");
    CHECK(last_reply("# refused").find("# refused: line too long") == 0);
    CHECK(plans_called == 0);
    type("go\n"); /* nothing was planned */
    run_ms();
    CHECK(last_reply("# refused").find("# refused: no move planned") == 0);
    CHECK(ticks_enabled == 0);
    type("plan 100 1.5 regen\n"); /* the next line is read afresh */
    run_ms();
    CHECK(last_reply("# planned").find("# planned regenerative (") == 0);
}

/* A host that stops reading mid-move but keeps sending commands (here `plan`, refused while
 * the axis moves) is still a host that does not read: the stall rule stops the move. */
static void scenario_plan_refused_host_stalled(void)
{
    int k;
    boot();
    type("move\n");
    run_for(0.5);
    host_rate = 0;
    for (k = 0; k < 15; k++) { /* 1.5 s of refused plans, one every 0.1 s */
        type("plan 10 1\n");
        run_for(0.1);
    }
    CHECK(pin_level[PIN_ENABLE] == LOW); /* stopped before the move's end (tf 2.3 s) */
    CHECK(omega_at_off >= 0.0 && omega_at_off < 1.0);
    CHECK(plans_called == 0);
    host_rate = 1 << 20;
    run_for(0.1);
    status_now();
    CHECK(status_is("fault", "host_stalled"));
}

/* Planning takes time on the target, the tick servoing the hold meanwhile: a 0.4 s plan is
 * within the supervisor's stretched 1 s; after the pass the loop timeout is 0.1 s again, for
 * a plan that was refused as for one that succeeded. */
static void scenario_plan_slow(void)
{
    uint32_t stall_at;
    boot();
    type("move\n");
    run_for(3.5);
    plan_ms = 400;
    type("plan 100 1.5\n");
    run_ms();
    CHECK(last_reply("# planned").find(" 222.600006 -> 100.000000 rad") != std::string::npos); /* the generated end, in float */
    CHECK(pin_level[PIN_ENABLE] == HIGH);
    type("plan 300 0.5\n"); /* refused by the planner, after 0.4 s */
    run_ms();
    CHECK(last_reply("# refused").find("# refused: move duration 0.5 s is at or below t_min") == 0);
    CHECK(pin_level[PIN_ENABLE] == HIGH);
    status_now();
    CHECK(status_is("holding", "none"));
    plan_ms = 0;
    loop_runs = false; /* then loop() stops: the 0.1 s timeout applies again */
    stall_at = ticks_enabled;
    run_for(0.5);
    CHECK(pin_level[PIN_ENABLE] == LOW);
    CHECK(ticks_enabled - stall_at > 95u && ticks_enabled - stall_at < 110u);
    loop_runs = true;
    status_now();
    CHECK(status_is("fault", "loop_stall"));
}

/* A plan that hangs: the tick goes on, and the stretched loop timeout (1 s) latches a fault
 * with the drive off while the planner still runs; the watchdog is fed by the tick. */
static void scenario_plan_hang(void)
{
    uint32_t enabled_at, fed;
    boot();
    type("move\n");
    run_for(3.5);
    plan_ms = 1500;
    enabled_at = ticks_enabled;
    fed = feeds;
    type("plan 100 1.5\n");
    run_ms();
    CHECK(ticks_enabled - enabled_at > 995u && ticks_enabled - enabled_at < 1010u);
    CHECK(pin_level[PIN_ENABLE] == LOW && dac_code[0] == 2048);
    CHECK(feeds - fed >= 1500u);
    plan_ms = 0;
    status_now();
    CHECK(status_is("fault", "loop_stall"));
    type("go\n"); /* a fault is latched: go refuses, the drive stays off */
    run_for(0.1);
    CHECK(last_reply("# refused").find("# refused: a fault is latched (loop_stall)") == 0);
    CHECK(pin_level[PIN_ENABLE] == LOW);
}

/* A planner that returns a NaN: the plan is refused, nothing is staged, the hold goes on,
 * and no non-finite value reaches the tick or the DAC. */
static void scenario_plan_nan(void)
{
    boot();
    type("move\n");
    run_for(3.5);
    plan_poison = true;
    type("plan 100 1.5\n");
    run_ms();
    plan_poison = false;
    CHECK(plans_called == 1);
    CHECK(last_reply("# planned") == "");
    CHECK(last_reply("# refused").find("# refused: the planned table is not finite") == 0);
    type("go\n");
    run_for(0.5);
    CHECK(last_reply("# refused").find("# refused: no move planned") == 0);
    status_now();
    CHECK(status_is("holding", "none"));
    CHECK(pin_level[PIN_ENABLE] == HIGH);
    CHECK(fabs(plant.theta - (double)EMTRAJ_MOVE_END) < 0.01);
}

/* A line the last host left unfinished is not the next host's: `move` typed in a terminal that
 * sends each key at once, then the terminal closed (DTR low) or the cable pulled (the bus
 * suspends) before Enter, must not run when the next host opens the port and sends a newline. */
static void scenario_partial_line_new_host(void)
{
    boot();
    type("move"); /* no Enter */
    run_for(0.01);
    host_dtr = false; /* the terminal is closed */
    run_for(0.05);
    host_dtr = true; /* another one opens the port, and its user presses Enter */
    run_for(0.01);
    type("\n");
    run_for(0.05);
    CHECK(enable_rises == 0 && ticks_enabled == 0);
    type("arm"); /* the same with the cable pulled and plugged in again */
    run_for(0.01);
    USB1_PORTSC1 = USB_PORTSC1_SUSP;
    run_for(0.05);
    USB1_PORTSC1 = 0;
    run_for(0.01);
    type("\n");
    run_for(0.05);
    CHECK(enable_rises == 0 && ticks_enabled == 0);
    status_now();
    CHECK(status_is("idle", "none"));
    type("move\n"); /* a whole line of the new host runs */
    run_for(0.01);
    CHECK(pin_level[PIN_ENABLE] == HIGH);
}

/* A line with a byte that is not printable text (a NUL from line noise or a binary sender, a
 * terminal's backspace) is refused whole: the NUL would end the C string early, and the head
 * before it run as another command (here the drive's profile instead of the one asked for). */
static void scenario_unprintable_line(void)
{
    static const char nul_line[] = "plan 100 1.5\0 regen\n";
    boot();
    host_in.append(nul_line, sizeof nul_line - 1u);
    run_for(0.002);
    CHECK(plans_called == 0);
    CHECK(last_reply("# planned") == "");
    CHECK(last_reply("# refused").find("# refused: a byte that is not printable text") == 0);
    type("mvo\b\bove\n"); /* typed with corrections: not run either */
    run_for(0.002);
    CHECK(last_reply("# refused").find("# refused: a byte that is not printable text") == 0);
    CHECK(ticks_enabled == 0);
    type("plan 100 1.5 regen\n"); /* the next line is read afresh */
    run_ms();
    CHECK(last_reply("# planned").find("# planned regenerative (") == 0);
}

/* Positions the controller cannot servo well are refused at rest: in the sketch's float build,
 * beyond 2^23 counts of 0 (12,868 rad) the float reference moves in steps coarser than one
 * count (0.25 rad near the int32 wrap, each a kick of the PID); past the int32 count's wrap the
 * count would jump by 2^32 mid-move, trip encoder_jump and cut the drive at speed.  Moves from
 * holding never re-zero the count, so a sequence of them gets there. */
static void scenario_plan_past_encoder_range(void)
{
    const double q = 6.283185307179586 / 4096.0; /* rad per count */
    const int64_t near_top = 2147483647LL - 1000000LL; /* counts: 1534 rad below the int32 wrap */
    boot();
    enc_offset = -(int64_t)llround(12800.0 / q); /* the axis was left at 12,800 rad */
    run_for(0.01);
    type("plan 12900 1.5 regen\n");
    run_ms();
    CHECK(last_reply("# planned") == "");
    CHECK(last_reply("# refused") == "# refused: the end is beyond +-12868 rad, where the controller's float "
                                      "reference is coarser than one count");
    type("go\n");
    run_for(0.05);
    CHECK(last_reply("# refused").find("# refused: no move planned") == 0);
    CHECK(ticks_enabled == 0);
    type("plan 12850 1.5 regen\ngo\n"); /* inside: it runs */
    run_for(2.0);
    status_now();
    CHECK(status_is("holding", "none"));
    CHECK(fabs(plant.theta - 50.0) < 0.01);
    type("stop\n");
    run_for(2.0);
    enc_offset = emtraj_plant_encoder_counts(&plant) - near_top; /* now near the wrap */
    type("plan 3200000 30 regen\n");
    run_ms();
    CHECK(last_reply("# refused") == "# refused: the start is beyond the encoder's count range (-3268463 to "
                                      "3268463 rad: a 32-bit count)");
    CHECK(plans_called == 1);
    status_now();
    CHECK(status_is("idle", "none"));
}

/* A decoder that stops counting (a broken wire) or counts backwards (A and B swapped) at the
 * start of a move: the reference runs away from the count, and following_error cuts the drive
 * within a tenth of a second, before the rotor is past the move's own speed. */
static void encoder_fault_at_start(int mode)
{
    uint32_t enabled_at;
    boot();
    enc_mode = mode;
    type("move\n");
    run_ms();
    enabled_at = ticks_enabled;
    run_for(0.2);
    CHECK(pin_level[PIN_ENABLE] == LOW && dac_code[0] == 2048);
    CHECK(ticks_enabled - enabled_at < 100u);
    CHECK(omega_at_off >= 0.0 && omega_at_off < 40.0); /* rad/s; the move itself is at 35 rad/s by 0.1 s */
    enc_mode = ENC_OK;
    status_now();
    CHECK(status_is("fault", "following_error"));
}

static void scenario_encoder_stuck(void) { encoder_fault_at_start(ENC_STUCK); }
static void scenario_encoder_reversed(void) { encoder_fault_at_start(ENC_REVERSED); }

/* Run on the sketch built with a calibrated DAC_STAGE_GAIN of 9.5 (tests/firmware/test_c_ctrl.py):
 * the stage then tops out at 9.72 V, below the generated [drive] reference_limit of 10 V, where
 * the DAC would clip unseen by the controller.  The sketch refuses the config: FAULT(config)
 * from boot, never enabled, and `reset` does not clear it. */
static void scenario_dac_below_reference_limit(void)
{
    boot();
    run_for(0.01);
    status_now();
    CHECK(status_is("fault", "config"));
    type("move\n");
    run_for(0.05);
    type("reset\narm\n");
    run_for(0.05);
    type("plan 10 1\ngo\n");
    run_for(0.05);
    CHECK(enable_rises == 0 && ticks_enabled == 0);
    status_now();
    CHECK(status_is("fault", "config"));
}

int main(int argc, char **argv)
{
    static const struct {
        const char *name;
        void (*run)(void);
    } scenarios[] = {{"boot", scenario_boot},           {"move", scenario_move},
                     {"host_stops_reading", scenario_host_stops_reading},
                     {"usb_loss", scenario_usb_loss},   {"drive_fault", scenario_drive_fault},
                     {"stop", scenario_stop},           {"loop_stall", scenario_loop_stall},
                     {"tick_stall", scenario_tick_stall}, {"slow_host", scenario_slow_host},
                     {"crash", scenario_crash},         {"banner", scenario_banner},
                     {"plan_go", scenario_plan_go},     {"plan_refused", scenario_plan_refused},
                     {"plan_while_moving", scenario_plan_while_moving},
                     {"long_line", scenario_long_line},
                     {"plan_refused_host_stalled", scenario_plan_refused_host_stalled},
                     {"plan_slow", scenario_plan_slow},     {"plan_hang", scenario_plan_hang},
                     {"plan_nan", scenario_plan_nan},       {"cable_pulled", scenario_cable_pulled},
                     {"start_while_turning", scenario_start_while_turning},
                     {"partial_line_new_host", scenario_partial_line_new_host},
                     {"unprintable_line", scenario_unprintable_line},
                     {"plan_past_encoder_range", scenario_plan_past_encoder_range},
                     {"encoder_stuck", scenario_encoder_stuck},
                     {"encoder_reversed", scenario_encoder_reversed},
                     {"dac_below_reference_limit", scenario_dac_below_reference_limit}};
    size_t k;
    if (argc != 2) {
        fprintf(stderr, "usage: sketch_harness SCENARIO\n");
        return 2;
    }
    for (k = 0; k < sizeof scenarios / sizeof scenarios[0]; k++) {
        if (!strcmp(argv[1], scenarios[k].name)) {
            scenarios[k].run();
            printf("%s: %s; %s\n", argv[1], failures ? "FAILED" : "ok", last_status().c_str());
            return failures != 0;
        }
    }
    fprintf(stderr, "sketch_harness: no scenario %s\n", argv[1]);
    return 2;
}
