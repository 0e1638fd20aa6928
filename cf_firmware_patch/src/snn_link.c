/*
 * snn_link.c: freshness and fallback state machine of the SNN deck link. The rules are in snn_link.h.
 */
#include "snn_link.h"

#include <string.h>

/* Finite test on the bit pattern, so that it holds under -ffast-math as well. */
static int snn_is_finite(float v) {
  uint32_t bits;
  memcpy(&bits, &v, sizeof(bits));
  return (bits & 0x7F800000u) != 0x7F800000u;
}

static float snn_abs(float v) { return v < 0.0f ? -v : v; }

void snn_link_default_config(snn_link_config_t *cfg) {
  cfg->enable = 0;
  cfg->axis_mask = SNN_AXIS_ROLL | SNN_AXIS_PITCH;
  cfg->gain = 1.0f;
  cfg->torque_limit = 32767.0f;
  cfg->recover_after = 10;
  cfg->track_err_max = 0.0f;
  cfg->track_err_periods = 25;
  cfg->max_age_us = 4000;
}

void snn_link_init(snn_link_t *link, const snn_link_config_t *cfg) {
  memset(link, 0, sizeof(*link));
  link->cfg = *cfg;
}

void snn_link_on_request_sent(snn_link_t *link, uint8_t seq, uint64_t now_us) {
  /* The current request stops being current: unanswered by now, its reply can never be used. */
  if (link->requests_sent >= 1 && !link->cur_answered && link->ever_seen) link->timeouts++;
  link->prev_seq = link->cur_seq;
  link->prev_sent_us = link->cur_sent_us;
  link->prev_answered = link->cur_answered;
  link->cur_seq = seq;
  link->cur_sent_us = now_us;
  link->cur_answered = 0;
  if (link->requests_sent < 2) link->requests_sent++;
}

/* Which of the two newest requests a sequence number answers: 2 current, 1 previous, 0 neither. */
static int snn_match(const snn_link_t *link, uint8_t seq, uint64_t rx_us) {
  if (link->requests_sent >= 1 && seq == link->cur_seq && rx_us >= link->cur_sent_us) return 2;
  if (link->requests_sent >= 2 && seq == link->prev_seq && rx_us >= link->prev_sent_us) return 1;
  return 0;
}

snn_reply_verdict_t snn_link_on_reply(snn_link_t *link, const snn_reply_t *reply, uint64_t now_us) {
  int which = snn_match(link, reply->seq, now_us);
  link->ever_seen = 1; /* a valid frame, on time or not: the deck is there */
  /* Only a reply to the current request is on time: once the next request is out, the period that
   * could have used this reply has already selected its torques. */
  if (which == 2 && link->cur_answered) {
    link->duplicate_replies++;
    return SNN_REPLY_DUPLICATE;
  }
  if (which == 1 && link->prev_answered) {
    link->duplicate_replies++;
    return SNN_REPLY_DUPLICATE;
  }
  if (which != 2) {
    link->stale_replies++;
    return SNN_REPLY_STALE;
  }
  link->cur_answered = 1;
  link->reply = *reply;
  link->reply_rx_us = now_us;
  link->have_reply = 1;
  link->deck_status = reply->status;
  uint64_t rtt = now_us - link->cur_sent_us;
  link->rtt_us = rtt > 0xFFFFFFFFu ? 0xFFFFFFFFu : (uint32_t)rtt;
  return SNN_REPLY_ACCEPTED;
}

void snn_link_on_bad_frames(snn_link_t *link, uint32_t count) { link->bad_frames += count; }

static int snn_reply_fresh(const snn_link_t *link, uint64_t now_us) {
  if (!link->have_reply) return 0;
  if (snn_match(link, link->reply.seq, link->reply_rx_us) == 0) return 0;
  return now_us >= link->reply_rx_us && now_us - link->reply_rx_us <= link->cfg.max_age_us;
}

/* Torques of the held reply; returns 1 when every enabled axis is finite and within the limit. */
static int snn_torques(snn_link_t *link, uint8_t axes) {
  int ok = snn_is_finite(link->cfg.gain) && snn_is_finite(link->cfg.torque_limit);
  for (int a = 0; a < SNN_LINK_AXES; ++a) {
    const float *t = &link->reply.terms[3 * a];
    float tau = link->cfg.gain * (t[0] + t[1] + t[2]);
    link->snn_torque[a] = tau;
    if ((axes >> a) & 1u) {
      if (!snn_is_finite(tau) || snn_abs(tau) > link->cfg.torque_limit) ok = 0;
    }
  }
  return ok;
}

static void snn_update_tracking(snn_link_t *link, const float rate_error[SNN_LINK_AXES], uint8_t axes) {
  if (link->cfg.track_err_max <= 0.0f || axes == 0) {
    link->track_over = 0;
    return;
  }
  int over = 0;
  for (int a = 0; a < SNN_LINK_AXES; ++a) {
    float e = rate_error[a];
    /* A non-finite error is treated as exceeding any cutoff. */
    if (((axes >> a) & 1u) && (!snn_is_finite(e) || snn_abs(e) > link->cfg.track_err_max)) over = 1;
  }
  link->track_over = over ? (uint16_t)(link->track_over + (link->track_over < 0xFFFFu)) : 0;
  uint16_t need = link->cfg.track_err_periods ? link->cfg.track_err_periods : 1;
  if (link->track_over >= need) link->track_tripped = 1;
}

uint8_t snn_link_select(snn_link_t *link, const float pid_out[SNN_LINK_AXES],
                        const float rate_error[SNN_LINK_AXES], uint8_t armed, uint64_t now_us,
                        float applied_out[SNN_LINK_AXES]) {
  const snn_link_config_t *cfg = &link->cfg;
  uint8_t axes = (uint8_t)(cfg->axis_mask & 0x07u);
  uint8_t previously_active = link->active_mask;

  /* Disarming or switching the SNN off clears a latched tracking trip. */
  if (!armed || !cfg->enable) {
    link->track_tripped = 0;
    link->track_over = 0;
  }

  int fresh = snn_reply_fresh(link, now_us);
  int running = fresh && (link->reply.status & SNN_LINK_DECK_RUNNING) &&
                !(link->reply.status & SNN_LINK_DECK_BYPASS);
  int valid = fresh && snn_torques(link, axes);
  if (fresh) {
    memcpy(link->terms, link->reply.terms, sizeof(link->terms));
  } else {
    memset(link->terms, 0, sizeof(link->terms));
    memset(link->snn_torque, 0, sizeof(link->snn_torque));
  }
  if (fresh && !valid) link->rejected++;

  int usable = running && valid;
  if (usable) {
    if (link->good_streak < 0xFFFFu) link->good_streak++;
  } else {
    link->good_streak = 0;
  }
  uint16_t need = cfg->recover_after ? cfg->recover_after : 1;

  snn_link_status_t status;
  if (!link->ever_seen) status = SNN_LINK_NO_DECK;
  else if (!fresh) status = SNN_LINK_TIMEOUT;
  else if (!valid) status = SNN_LINK_BAD_DATA;
  else if (!running) status = SNN_LINK_DECK_IDLE;
  else if (link->track_tripped) status = SNN_LINK_TRACKING;
  else if (link->good_streak < need) status = SNN_LINK_RECOVERING;
  else status = SNN_LINK_OK;

  uint8_t active = (status == SNN_LINK_OK && cfg->enable && armed) ? axes : 0;
  /* The monitor judges the axes the SNN would drive now; a trip takes effect this very period. */
  snn_update_tracking(link, rate_error, active);
  if (active && link->track_tripped) {
    status = SNN_LINK_TRACKING;
    active = 0;
  }

  for (int a = 0; a < SNN_LINK_AXES; ++a) {
    float out = ((active >> a) & 1u) ? link->snn_torque[a] : pid_out[a];
    link->applied[a] = out;
    applied_out[a] = out;
  }
  if (previously_active && !active) link->fallbacks++;
  link->active_mask = active;
  link->status = (uint8_t)status;
  return active;
}

uint32_t snn_link_sizeof(void) { return (uint32_t)sizeof(snn_link_t); }

void snn_link_note_controller(snn_link_t *link, uint8_t is_pid) {
  if (is_pid) return;
  link->status = (uint8_t)SNN_LINK_NOT_PID;
  link->active_mask = 0;
}
