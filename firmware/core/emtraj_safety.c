/* emtraj_safety.c - see emtraj_safety.h. */
#include "emtraj_safety.h"

void emtraj_safety_default_config(emtraj_safety_config_t *cfg)
{
    cfg->drive_fault_ticks = 3u;
    cfg->enable_settle_ticks = 20u;
    cfg->loop_timeout_ticks = 100u;
    cfg->host_timeout_ticks = 250u;
    cfg->tick_timeout_us = 5000u;
}

int emtraj_safety_init(emtraj_safety_t *s, const emtraj_safety_config_t *cfg)
{
    int rc = 0;
    if (cfg->drive_fault_ticks < 1u || cfg->loop_timeout_ticks < 1u || cfg->host_timeout_ticks < 1u
        || cfg->tick_timeout_us < 1u) {
        emtraj_safety_default_config(&s->cfg);
        rc = -1;
    } else {
        s->cfg = *cfg;
    }
    s->now = 0u;
    s->enabled_for = 0u;
    s->fault_run = 0u;
    s->loop_seen = 0u;
    s->host_seen = 0u;
    s->host_connected = 0;
    s->streaming = 0;
    s->tick_seen = 0u;
    s->tick_seen_us = 0u;
    s->tick_watched = 0;
    return rc;
}

static uint32_t sat_inc(uint32_t x) { return x < UINT32_MAX ? x + 1u : x; }

emtraj_fault_t emtraj_safety_tick(emtraj_safety_t *s, emtraj_ctrl_t *c, int drive_fault)
{
    const emtraj_safety_config_t *k = &s->cfg;
    s->now++;
    if (!emtraj_ctrl_drive_enabled(c)) {
        s->enabled_for = 0u;
        s->fault_run = 0u;
        return EMTRAJ_FAULT_NONE;
    }
    s->enabled_for = sat_inc(s->enabled_for);
    /* the drive's own fault: it has stopped driving, so drive off at once */
    s->fault_run = (drive_fault && s->enabled_for > k->enable_settle_ticks) ? sat_inc(s->fault_run) : 0u;
    if (s->fault_run >= k->drive_fault_ticks) {
        emtraj_ctrl_trip(c, EMTRAJ_FAULT_DRIVE);
        return EMTRAJ_FAULT_DRIVE;
    }
    /* unsigned differences: correct across the wrap of now */
    if (s->now - s->loop_seen > k->loop_timeout_ticks) {
        emtraj_ctrl_abort(c, EMTRAJ_FAULT_LOOP_STALL);
        return EMTRAJ_FAULT_LOOP_STALL;
    }
    if (!s->host_connected) {
        emtraj_ctrl_abort(c, EMTRAJ_FAULT_HOST_LOST);
        return EMTRAJ_FAULT_HOST_LOST;
    }
    if (s->streaming && s->now - s->host_seen > k->host_timeout_ticks) {
        emtraj_ctrl_abort(c, EMTRAJ_FAULT_HOST_STALLED);
        return EMTRAJ_FAULT_HOST_STALLED;
    }
    return EMTRAJ_FAULT_NONE;
}

void emtraj_safety_loop(emtraj_safety_t *s, int host_connected, int streaming, int host_progress)
{
    s->loop_seen = s->now;
    s->host_connected = host_connected != 0;
    if (!s->streaming || !streaming || host_progress)
        s->host_seen = s->now; /* the stall clock runs only while rows wait for the host */
    s->streaming = streaming != 0;
}

int emtraj_safety_tick_stalled(emtraj_safety_t *s, uint32_t now_us)
{
    if (!s->tick_watched || s->now != s->tick_seen) {
        s->tick_watched = 1;
        s->tick_seen = s->now;
        s->tick_seen_us = now_us;
        return 0;
    }
    return now_us - s->tick_seen_us >= s->cfg.tick_timeout_us;
}
