/*
 * Fault-injection tests of snn_link (the freshness/fallback state machine), run on the host.
 * A simulated deck answers each request over a byte stream that goes through the shared protocol
 * parser (cf_deck_uart.h), so garbage, bit flips and truncation are tested end to end.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cf_deck_uart.h"
#include "snn_link.h"

#include "check.h"

#define PERIOD_US 2000u

/* ---- a simulated deck on a byte link ---- */
typedef enum {
  FAULT_NONE,
  FAULT_SILENT,    /* no reply */
  FAULT_FLIP_BIT,  /* one bit flipped (bit index = fault_arg) */
  FAULT_TRUNCATE,  /* only fault_arg bytes */
  FAULT_GARBAGE,   /* fault_arg random bytes instead of the reply */
  FAULT_DUPLICATE, /* the reply twice */
  FAULT_STALE_SEQ, /* answers with seq - fault_arg */
  FAULT_IDLE,      /* status RESET instead of RUNNING */
  FAULT_HUGE,      /* terms that sum beyond int16 */
} fault_t;

#define MAX_PENDING 64
typedef struct {
  uint64_t at_us;
  uint8_t bytes[2 * CFDECK_MAX_FRAME_LEN + 64];
  int len;
} pending_t;

typedef struct {
  snn_link_t link;
  cfdeck_parser_t parser;
  uint32_t parser_bad_reported;
  uint64_t now;
  uint8_t seq;
  uint32_t latency_us;
  pending_t pending[MAX_PENDING];
  int n_pending;
  fault_t fault;
  int fault_arg;
  uint8_t armed;
  float pid[3];
  float err[3];
  float applied[3];
  uint8_t active;
  unsigned rng;
  uint64_t dead_after; /* the deck sends nothing that would reach the wire after this time */
} sim_t;

static unsigned sim_rand(sim_t *s) {
  s->rng = s->rng * 1103515245u + 12345u;
  return (s->rng >> 16) & 0x7FFFu;
}

/* The deck's terms for a request: deterministic, so the applied torque is checkable. */
static void deck_terms(int16_t terms[9]) {
  for (int a = 0; a < 3; ++a) {
    terms[3 * a + 0] = (int16_t)(100 * (a + 1));
    terms[3 * a + 1] = (int16_t)(10 * (a + 1));
    terms[3 * a + 2] = (int16_t)(a + 1);
  }
}
static float deck_torque(int axis) { return (float)(111 * (axis + 1)); }

static void sim_init(sim_t *s, uint32_t latency_us) {
  memset(s, 0, sizeof(*s));
  snn_link_config_t cfg;
  snn_link_default_config(&cfg);
  cfg.enable = 1;
  snn_link_init(&s->link, &cfg);
  cfdeck_parser_init(&s->parser, CFDECK_TYPE_REPLY);
  s->latency_us = latency_us;
  s->armed = 1;
  s->pid[0] = -1000.0f;
  s->pid[1] = -2000.0f;
  s->pid[2] = -3000.0f;
  s->rng = 12345u;
  s->dead_after = UINT64_MAX;
}

static void sim_schedule(sim_t *s, uint64_t at, const uint8_t *bytes, int len) {
  if (at > s->dead_after) return;
  if (s->n_pending >= MAX_PENDING) {
    printf("sim: pending overflow\n");
    exit(2);
  }
  pending_t *p = &s->pending[s->n_pending++];
  p->at_us = at;
  memcpy(p->bytes, bytes, (size_t)len);
  p->len = len;
}

/* Deliver, in time order, all bytes due by `until`. */
static void sim_deliver(sim_t *s, uint64_t until) {
  for (;;) {
    int best = -1;
    for (int i = 0; i < s->n_pending; ++i) {
      if (s->pending[i].at_us <= until && (best < 0 || s->pending[i].at_us < s->pending[best].at_us)) best = i;
    }
    if (best < 0) return;
    pending_t p = s->pending[best];
    s->pending[best] = s->pending[--s->n_pending];
    uint8_t frame[CFDECK_MAX_FRAME_LEN];
    for (int i = 0; i < p.len; ++i) {
      if (cfdeck_parser_feed(&s->parser, p.bytes[i], frame)) {
        cfdeck_reply_t wire;
        cfdeck_decode_reply(frame, &wire);
        snn_reply_t r;
        r.seq = wire.seq;
        r.status = wire.status;
        for (int k = 0; k < 9; ++k) r.terms[k] = (float)wire.terms[k];
        snn_link_on_reply(&s->link, &r, p.at_us);
      }
    }
    uint32_t bad = s->parser.crc_errors + s->parser.header_errors;
    snn_link_on_bad_frames(&s->link, bad - s->parser_bad_reported);
    s->parser_bad_reported = bad;
  }
}

/* One attitude period: deliver what arrived, send the request, select, let the deck answer. */
static uint8_t sim_step(sim_t *s) {
  sim_deliver(s, s->now);
  s->seq++;
  snn_link_on_request_sent(&s->link, s->seq, s->now);
  s->active = snn_link_select(&s->link, s->pid, s->err, s->armed, s->now, s->applied);

  cfdeck_reply_t rep;
  rep.seq = s->seq;
  rep.status = CFDECK_STATUS_RUNNING;
  deck_terms(rep.terms);
  if (s->fault == FAULT_STALE_SEQ) rep.seq = (uint8_t)(s->seq - s->fault_arg);
  if (s->fault == FAULT_IDLE) rep.status = CFDECK_STATUS_RESET;
  if (s->fault == FAULT_HUGE) {
    for (int k = 0; k < 9; ++k) rep.terms[k] = 30000;
  }
  uint8_t bytes[CFDECK_REPLY_LEN * 2 + 64];
  int len = CFDECK_REPLY_LEN;
  cfdeck_encode_reply(&rep, bytes);
  switch (s->fault) {
    case FAULT_SILENT: len = 0; break;
    case FAULT_FLIP_BIT: bytes[s->fault_arg / 8] ^= (uint8_t)(1u << (s->fault_arg % 8)); break;
    case FAULT_TRUNCATE: len = s->fault_arg; break;
    case FAULT_GARBAGE:
      len = s->fault_arg;
      for (int i = 0; i < len; ++i) bytes[i] = (uint8_t)sim_rand(s);
      break;
    case FAULT_DUPLICATE:
      memcpy(bytes + CFDECK_REPLY_LEN, bytes, CFDECK_REPLY_LEN);
      len = 2 * CFDECK_REPLY_LEN;
      break;
    default: break;
  }
  if (len > 0) sim_schedule(s, s->now + s->latency_us, bytes, len);
  s->now += PERIOD_US;
  return s->active;
}

static int run(sim_t *s, int periods) {
  int active_periods = 0;
  for (int i = 0; i < periods; ++i) active_periods += sim_step(s) != 0;
  return active_periods;
}

/* ---- tests ---- */

static void test_nominal_and_recover_after_k(void) {
  sim_t s;
  sim_init(&s, 900);
  int first_active = -1;
  for (int i = 0; i < 40; ++i) {
    if (sim_step(&s) && first_active < 0) first_active = i;
  }
  /* Reply to request 0 is first used in period 1: streak reaches K = 10 in period 10. */
  CHECK(first_active == 10, "first active period %d, want 10", first_active);
  CHECK(s.active == (SNN_AXIS_ROLL | SNN_AXIS_PITCH), "active mask %u", s.active);
  CHECK(s.applied[0] == deck_torque(0) && s.applied[1] == deck_torque(1), "applied %f %f", s.applied[0],
        s.applied[1]);
  CHECK(s.applied[2] == s.pid[2], "yaw must stay on the PID: %f", s.applied[2]);
  CHECK(s.link.status == SNN_LINK_OK, "status %u", s.link.status);
  CHECK(s.link.rtt_us == 900, "rtt %u", s.link.rtt_us);
  CHECK(s.link.timeouts == 0 && s.link.bad_frames == 0 && s.link.stale_replies == 0, "counters");
  CHECK(s.link.snn_torque[2] == deck_torque(2), "yaw torque computed even when not applied");
}

static void test_status_starts_no_deck(void) {
  snn_link_t link;
  snn_link_config_t cfg;
  snn_link_default_config(&cfg);
  cfg.enable = 1;
  snn_link_init(&link, &cfg);
  CHECK(link.status == SNN_LINK_NO_DECK, "initial status %u", link.status);
  float pid[3] = {1, 2, 3}, err[3] = {0, 0, 0}, out[3];
  for (int i = 0; i < 100; ++i) {
    snn_link_on_request_sent(&link, (uint8_t)i, (uint64_t)i * PERIOD_US);
    CHECK(snn_link_select(&link, pid, err, 1, (uint64_t)i * PERIOD_US, out) == 0, "active without deck");
  }
  CHECK(link.status == SNN_LINK_NO_DECK, "status without deck %u", link.status);
  CHECK(out[0] == 1 && out[1] == 2 && out[2] == 3, "PID output passes through");
  CHECK(link.timeouts == 0, "no timeouts before the deck was ever seen: %u", link.timeouts);
}

static void test_silence_falls_back_within_two_periods(void) {
  sim_t s;
  sim_init(&s, 700);
  run(&s, 30);
  CHECK(s.active, "active before silence");
  s.fault = FAULT_SILENT;
  /* Request k (k = the period now starting) is unanswered. Period k still uses reply k-1; k+1 must not. */
  CHECK(sim_step(&s) != 0, "period k still uses the reply to k-1");
  CHECK(sim_step(&s) == 0, "period k+1 must fall back");
  CHECK(s.link.status == SNN_LINK_TIMEOUT, "status %u", s.link.status);
  CHECK(s.applied[0] == s.pid[0] && s.applied[1] == s.pid[1], "PID applied after fallback");
  CHECK(s.link.fallbacks == 1, "fallbacks %u", s.link.fallbacks);
  run(&s, 10);
  CHECK(s.link.timeouts >= 10, "timeouts counted: %u", s.link.timeouts);
  /* Deck comes back: exactly K good periods before authority. */
  s.fault = FAULT_NONE;
  int periods = 0;
  while (!sim_step(&s) && periods < 100) periods++;
  CHECK(periods == 10, "periods on the PID after the deck returns: %d, want 10 (1 + K-1)", periods);
}

/* The fallback bound: from the instant the deck goes quiet to the first period on the PID <= 4 ms,
 * for every phase of the failure and every latency the deck may have. */
static void test_fallback_bound_4ms(void) {
  uint32_t worst = 0;
  for (uint32_t latency = 50; latency < PERIOD_US; latency += 50) {
    for (uint32_t phase = 0; phase < PERIOD_US; phase += 50) {
      sim_t s;
      sim_init(&s, latency);
      run(&s, 30);
      CHECK(s.active, "active before the failure (latency %u)", latency);
      /* The deck dies at t_fail: nothing it would have put on the wire after that arrives. */
      uint64_t t_fail = s.now + phase;
      s.dead_after = t_fail;
      for (int i = 0; i < s.n_pending;) {
        if (s.pending[i].at_us > t_fail) s.pending[i] = s.pending[--s.n_pending];
        else ++i;
      }
      uint64_t t_fallback = 0;
      for (int i = 0; i < 10; ++i) {
        uint64_t t = s.now;
        if (!sim_step(&s)) {
          t_fallback = t;
          break;
        }
      }
      CHECK(t_fallback > 0, "no fallback (latency %u, phase %u)", latency, phase);
      uint32_t delay = (uint32_t)(t_fallback > t_fail ? t_fallback - t_fail : 0);
      if (delay > worst) worst = delay;
      CHECK(delay <= 4000, "fallback %u us after the deck died (latency %u, phase %u)", delay, latency, phase);
    }
  }
  printf("  worst fallback delay over latency x phase sweep: %u us (bound 4000)\n", worst);
}

static void test_late_deck_never_drives(void) {
  sim_t s;
  sim_init(&s, PERIOD_US + 300); /* answers one period late */
  int active = run(&s, 200);
  CHECK(active == 0, "a deck one period late drove %d periods", active);
  CHECK(s.link.status == SNN_LINK_TIMEOUT, "status %u", s.link.status);
  CHECK(s.link.stale_replies >= 190, "stale replies %u", s.link.stale_replies);
  CHECK(s.link.timeouts >= 190, "a late deck's requests count as timeouts: %u", s.link.timeouts);
}

static void test_garbage_only(void) {
  sim_t s;
  sim_init(&s, 800);
  s.fault = FAULT_GARBAGE;
  s.fault_arg = 24;
  int active = run(&s, 500);
  CHECK(active == 0, "garbage drove %d periods", active);
  CHECK(s.link.status == SNN_LINK_NO_DECK, "garbage only: status %u, want NO_DECK", s.link.status);
}

static void test_garbage_between_frames_resyncs(void) {
  sim_t s;
  sim_init(&s, 800);
  run(&s, 20);
  /* Garbage bursts between good replies (delivered before each reply). */
  int active = 0;
  for (int i = 0; i < 200; ++i) {
    uint8_t junk[16];
    for (int k = 0; k < 16; ++k) junk[k] = (uint8_t)sim_rand(&s);
    junk[0] = CFDECK_SYNC; /* make it look like a frame start */
    sim_schedule(&s, s.now + 100, junk, 16);
    active += sim_step(&s) != 0;
  }
  CHECK(active >= 150, "with garbage between frames the SNN drove only %d of 200 periods", active);
  CHECK(s.link.bad_frames > 0, "garbage was not counted as bad frames");
}

static void test_every_single_bit_flip_rejected(void) {
  for (int bit = 0; bit < (int)CFDECK_REPLY_LEN * 8; ++bit) {
    sim_t s;
    sim_init(&s, 600);
    run(&s, 20);
    s.fault = FAULT_FLIP_BIT;
    s.fault_arg = bit;
    run(&s, 3);
    CHECK(s.active == 0, "bit %d flipped: still active", bit);
    CHECK(s.link.status == SNN_LINK_TIMEOUT, "bit %d: status %u", bit, s.link.status);
  }
  /* and a flip never yields a reply with altered content */
  sim_t s;
  sim_init(&s, 600);
  s.fault = FAULT_FLIP_BIT;
  s.fault_arg = 8 * 6 + 3; /* inside roll P */
  run(&s, 50);
  CHECK(s.link.ever_seen == 0, "a corrupted frame was accepted");
  CHECK(s.link.bad_frames > 0, "bit flips not counted");
}

static void test_truncated_frames(void) {
  sim_t s;
  sim_init(&s, 800);
  run(&s, 20);
  s.fault = FAULT_TRUNCATE;
  s.fault_arg = 20;
  run(&s, 3);
  CHECK(s.active == 0, "truncated frames kept the SNN active");
  /* Good frames after truncated ones are found again (the parser resynchronises). */
  s.fault = FAULT_NONE;
  int active = run(&s, 40);
  CHECK(active >= 25, "after truncation the SNN drove %d of 40 periods", active);
}

static void test_duplicates_and_stale_sequence(void) {
  sim_t s;
  sim_init(&s, 800);
  s.fault = FAULT_DUPLICATE;
  int active = run(&s, 40);
  CHECK(active >= 25, "duplicates broke the link: %d", active);
  CHECK(s.link.duplicate_replies >= 35, "duplicates counted: %u", s.link.duplicate_replies);

  sim_init(&s, 800);
  run(&s, 20);
  s.fault = FAULT_STALE_SEQ;
  s.fault_arg = 2; /* answers request n-2 */
  active = run(&s, 40);
  CHECK(active <= 1, "stale sequence numbers drove %d periods", active);
  CHECK(s.link.stale_replies >= 38, "stale replies %u", s.link.stale_replies);
}

static void test_nan_and_out_of_range(void) {
  snn_link_t link;
  snn_link_config_t cfg;
  snn_link_default_config(&cfg);
  cfg.enable = 1;
  cfg.recover_after = 3;
  cfg.torque_limit = 5000.0f;
  snn_link_init(&link, &cfg);
  float pid[3] = {7, 8, 9}, err[3] = {0, 0, 0}, out[3];
  uint64_t t = 0;
  uint8_t seq = 0;
  float good[9] = {100, 10, 1, 200, 20, 2, 0, 0, 0};
  int pattern[] = {0, 0, 0, 0, 1, 0, 2, 0, 0, 0, 3}; /* 0 good, 1 NaN, 2 too large, 3 inf gain */
  uint8_t expect_active[] = {0, 0, 0, 1, 0, 0, 0, 0, 0, 1, 0};
  uint8_t expect_status[] = {SNN_LINK_TIMEOUT, SNN_LINK_RECOVERING, SNN_LINK_RECOVERING, SNN_LINK_OK,
                             SNN_LINK_BAD_DATA, SNN_LINK_RECOVERING, SNN_LINK_BAD_DATA, SNN_LINK_RECOVERING,
                             SNN_LINK_RECOVERING, SNN_LINK_OK, SNN_LINK_BAD_DATA};
  for (int i = 0; i < (int)(sizeof(pattern) / sizeof(pattern[0])); ++i) {
    snn_link_on_request_sent(&link, ++seq, t);
    link.cfg.gain = pattern[i] == 3 ? INFINITY : 1.0f;
    /* select uses the reply to the previous request, sent last period */
    uint8_t a = snn_link_select(&link, pid, err, 1, t, out);
    if (i > 0) {
      CHECK((a != 0) == expect_active[i], "period %d: active %u want %u", i, a, expect_active[i]);
      CHECK(link.status == expect_status[i], "period %d: status %u want %u", i, link.status, expect_status[i]);
      if (!a) CHECK(out[0] == 7 && out[1] == 8, "period %d: PID not applied", i);
    }
    snn_reply_t r = {.seq = seq, .status = SNN_LINK_DECK_RUNNING};
    memcpy(r.terms, good, sizeof(good));
    int next = i + 1 < (int)(sizeof(pattern) / sizeof(pattern[0])) ? pattern[i + 1] : 0;
    if (next == 1) r.terms[1] = NAN;
    if (next == 2) r.terms[3] = 6000.0f;
    snn_link_on_reply(&link, &r, t + 500);
    t += PERIOD_US;
  }
  CHECK(link.rejected == 3, "rejected %u", link.rejected);
}

static void test_yaw_nan_ignored_when_yaw_disabled(void) {
  snn_link_t link;
  snn_link_config_t cfg;
  snn_link_default_config(&cfg);
  cfg.enable = 1;
  cfg.recover_after = 1;
  snn_link_init(&link, &cfg);
  float pid[3] = {0, 0, 0}, err[3] = {0, 0, 0}, out[3];
  snn_link_on_request_sent(&link, 1, 0);
  snn_reply_t r = {.seq = 1, .status = SNN_LINK_DECK_RUNNING, .terms = {1, 1, 1, 2, 2, 2, NAN, 0, 0}};
  snn_link_on_reply(&link, &r, 400);
  snn_link_on_request_sent(&link, 2, 2000);
  CHECK(snn_link_select(&link, pid, err, 1, 2000, out) == (SNN_AXIS_ROLL | SNN_AXIS_PITCH),
        "yaw NaN must not matter with yaw disabled: status %u", link.status);
  link.cfg.axis_mask = 7;
  snn_link_on_reply(&link, &(snn_reply_t){.seq = 2, .status = 1, .terms = {1, 1, 1, 2, 2, 2, NAN, 0, 0}}, 3000);
  snn_link_on_request_sent(&link, 3, 4000);
  CHECK(snn_link_select(&link, pid, err, 1, 4000, out) == 0 && link.status == SNN_LINK_BAD_DATA,
        "yaw NaN with yaw enabled must reject: status %u", link.status);
}

static void test_out_of_range_on_the_wire(void) {
  sim_t s;
  sim_init(&s, 800);
  run(&s, 20);
  s.fault = FAULT_HUGE; /* 3 x 30000 per axis: beyond the default limit of 32767 */
  run(&s, 3);
  CHECK(s.active == 0 && s.link.status == SNN_LINK_BAD_DATA, "huge torques: active %u status %u", s.active,
        s.link.status);
}

static void test_deck_idle_and_switches(void) {
  sim_t s;
  sim_init(&s, 800);
  s.fault = FAULT_IDLE;
  CHECK(run(&s, 50) == 0, "an idle (reset) deck drove the motors");
  CHECK(s.link.status == SNN_LINK_DECK_IDLE, "status %u", s.link.status);

  sim_init(&s, 800);
  s.link.cfg.enable = 0;
  CHECK(run(&s, 50) == 0, "SNN drove while switched off");
  CHECK(s.link.status == SNN_LINK_OK, "status while off still reports the link: %u", s.link.status);
  s.link.cfg.enable = 1;
  CHECK(sim_step(&s) != 0, "switching on with a healthy link acts at once");
  s.link.cfg.axis_mask = SNN_AXIS_ROLL | SNN_AXIS_PITCH | SNN_AXIS_YAW;
  sim_step(&s);
  CHECK(s.active == 7 && s.applied[2] == deck_torque(2), "yaw enabled: active %u yaw %f", s.active,
        s.applied[2]);
  s.link.cfg.gain = 0.5f;
  sim_step(&s);
  CHECK(s.applied[0] == 0.5f * deck_torque(0), "gain: %f", s.applied[0]);
  s.armed = 0;
  CHECK(sim_step(&s) == 0, "never active when disarmed");
}

static void test_sequence_wrap_does_not_revive_old_reply(void) {
  sim_t s;
  sim_init(&s, 800);
  run(&s, 20);
  s.fault = FAULT_SILENT;
  int active = 0;
  for (int i = 0; i < 600; ++i) {
    active += sim_step(&s) != 0;
  }
  CHECK(active == 1, "an old reply revived after sequence wrap: %d active periods", active);
}

static void test_stalled_loop_max_age(void) {
  snn_link_t link;
  snn_link_config_t cfg;
  snn_link_default_config(&cfg);
  cfg.enable = 1;
  cfg.recover_after = 1;
  snn_link_init(&link, &cfg);
  float pid[3] = {0, 0, 0}, err[3] = {0, 0, 0}, out[3];
  snn_link_on_request_sent(&link, 1, 0);
  snn_link_on_reply(&link, &(snn_reply_t){.seq = 1, .status = 1, .terms = {1}}, 500);
  snn_link_on_request_sent(&link, 2, 10000); /* the loop stalled for 10 ms */
  CHECK(snn_link_select(&link, pid, err, 1, 10000, out) == 0, "a 9.5 ms old reply was used");
}

static void test_tracking_monitor(void) {
  sim_t s;
  sim_init(&s, 800);
  s.link.cfg.track_err_max = 100.0f;
  s.link.cfg.track_err_periods = 5;
  run(&s, 20);
  CHECK(s.active, "active before tracking error");
  s.err[1] = 150.0f;
  int active = 0;
  for (int i = 0; i < 4; ++i) active += sim_step(&s) != 0;
  CHECK(active == 4, "tripped too early (%d of 4)", active);
  CHECK(sim_step(&s) == 0 && s.link.status == SNN_LINK_TRACKING, "no trip after 5 periods: status %u",
        s.link.status);
  s.err[1] = 0.0f;
  CHECK(run(&s, 30) == 0, "tracking trip must latch");
  s.armed = 0;
  sim_step(&s);
  s.armed = 1;
  int periods = 0;
  while (!sim_step(&s) && periods < 50) periods++;
  CHECK(periods < 15, "re-arming did not clear the trip (%d periods)", periods);
  /* a short excursion does not trip */
  s.err[0] = -500.0f;
  run(&s, 3);
  s.err[0] = 0.0f;
  CHECK(run(&s, 10) == 10, "a 3-period excursion tripped a 5-period monitor");
}

static void test_out_of_order_reply_is_stale(void) {
  snn_link_t link;
  snn_link_config_t cfg;
  snn_link_default_config(&cfg);
  snn_link_init(&link, &cfg);
  snn_link_on_request_sent(&link, 1, 0);
  snn_link_on_request_sent(&link, 2, 2000);
  snn_reply_t r2 = {.seq = 2, .status = 1};
  snn_reply_t r1 = {.seq = 1, .status = 1};
  CHECK(snn_link_on_reply(&link, &r2, 2500) == SNN_REPLY_ACCEPTED, "reply to current");
  CHECK(snn_link_on_reply(&link, &r1, 2600) == SNN_REPLY_STALE, "older reply after newer must be stale");
  CHECK(link.reply.seq == 2, "held reply %u", link.reply.seq);
  CHECK(snn_link_on_reply(&link, &r2, 2700) == SNN_REPLY_DUPLICATE, "duplicate");
}

int main(void) {
  test_status_starts_no_deck();
  test_nominal_and_recover_after_k();
  test_silence_falls_back_within_two_periods();
  test_fallback_bound_4ms();
  test_late_deck_never_drives();
  test_garbage_only();
  test_garbage_between_frames_resyncs();
  test_every_single_bit_flip_rejected();
  test_truncated_frames();
  test_duplicates_and_stale_sequence();
  test_nan_and_out_of_range();
  test_yaw_nan_ignored_when_yaw_disabled();
  test_out_of_range_on_the_wire();
  test_deck_idle_and_switches();
  test_sequence_wrap_does_not_revive_old_reply();
  test_stalled_loop_max_age();
  test_tracking_monitor();
  test_out_of_order_reply_is_stale();
  printf("test_snn_link: %d checks, %d failures\n", checks, failures);
  return failures ? 1 : 0;
}
