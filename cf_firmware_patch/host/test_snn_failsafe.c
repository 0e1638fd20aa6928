/*
 * Host test of snn_failsafe.c, the link-loss landing rule (snn_failsafe.h): the timing edge at every
 * tick rate the driver could use, the failsafe switched off, a link that returns before and during the
 * landing, a Crazyflie that is not flying, the landed state and the landing duration (all armed
 * explicitly, arm = 1); then the arming rule: a flight with no radio link is never landed, a flight arms
 * itself at its first link up in flight, and each flight arms anew.
 */
#include <math.h>
#include <stdio.h>

#include "snn_failsafe.h"

#include "check.h"

#define MS 1000ull

static int near(float a, float b) { return fabsf(a - b) <= 1e-5f * (1.0f + fabsf(b)); }

/* Flying with the link dropping at drop_us: the land comes exactly at the first tick >= the first
 * link-down tick + land_ms, once, with the duration for the height. */
static void test_timing_edges(void) {
  const uint16_t land_ms_values[] = {1, 20, 499, 500, 1000, 65535};
  const uint64_t tick_us_values[] = {10 * MS, 20 * MS, 33 * MS, 100 * MS};
  const uint64_t drop_offsets_us[] = {0, 1, 7 * MS + 3};
  for (unsigned a = 0; a < sizeof(land_ms_values) / sizeof(land_ms_values[0]); ++a) {
    for (unsigned b = 0; b < sizeof(tick_us_values) / sizeof(tick_us_values[0]); ++b) {
      for (unsigned c = 0; c < sizeof(drop_offsets_us) / sizeof(drop_offsets_us[0]); ++c) {
        const uint16_t land_ms = land_ms_values[a];
        const uint64_t tick = tick_us_values[b];
        const uint64_t drop = 2000 * MS + drop_offsets_us[c];
        snn_safe_t s;
        snn_safe_init(&s);
        uint64_t first_down = 0, landed_at = 0;
        int lands = 0;
        const uint64_t end = drop + (uint64_t)land_ms * MS + 5 * tick;
        for (uint64_t t = tick; t <= end; t += tick) {
          const uint8_t up = t < drop;
          if (!up && first_down == 0) first_down = t;
          snn_safe_action_t act = snn_safe_step(&s, land_ms, 1, t, up, 1, 0.5f);
          if (up) CHECK(s.state == SNN_SAFE_WATCHING, "state %u while the link is up", s.state);
          if (act.land) {
            lands++;
            landed_at = t;
            CHECK(near(act.duration_s, 1.25f), "duration %g for z 0.5", (double)act.duration_s);
          }
        }
        CHECK(lands == 1, "land_ms %u tick %llu: %d lands", land_ms, (unsigned long long)tick, lands);
        const uint64_t due = first_down + (uint64_t)land_ms * MS;
        CHECK(landed_at >= due && landed_at < due + tick, "land_ms %u tick %llu: land at %llu, due %llu",
              land_ms, (unsigned long long)tick, (unsigned long long)landed_at, (unsigned long long)due);
        CHECK(s.state == SNN_SAFE_LANDING, "state %u after the land", s.state);
        CHECK(s.landings == 1, "landings %u", s.landings);
      }
    }
  }
  /* the exact edge, 1 us either side */
  snn_safe_t s;
  snn_safe_init(&s);
  snn_safe_step(&s, 500, 1, 1000 * MS, 0, 1, 1.0f);
  CHECK(!snn_safe_step(&s, 500, 1, 1500 * MS - 1, 0, 1, 1.0f).land, "land 1 us early");
  snn_safe_action_t act = snn_safe_step(&s, 500, 1, 1500 * MS, 0, 1, 1.0f);
  CHECK(act.land && near(act.duration_s, 2.5f), "no land on the edge (%d, %g)", act.land,
        (double)act.duration_s);
}

static void test_disabled(void) {
  snn_safe_t s;
  snn_safe_init(&s);
  for (uint64_t t = 0; t <= 20000 * MS; t += 20 * MS) {
    snn_safe_action_t act = snn_safe_step(&s, 0, 1, t, 0, 1, 1.0f);
    CHECK(!act.land && s.state == SNN_SAFE_IDLE, "landMs 0 acted at %llu", (unsigned long long)t);
  }
  /* switching it off during a landing: idle, no further action */
  snn_safe_init(&s);
  snn_safe_step(&s, 100, 1, 0, 0, 1, 1.0f);
  CHECK(snn_safe_step(&s, 100, 1, 100 * MS, 0, 1, 1.0f).land, "no land");
  snn_safe_step(&s, 0, 1, 120 * MS, 0, 1, 1.0f);
  CHECK(s.state == SNN_SAFE_IDLE, "state %u after landMs = 0", s.state);
  /* and on again: a new timer from the next tick */
  CHECK(!snn_safe_step(&s, 100, 1, 140 * MS, 0, 1, 1.0f).land, "landed at once after re-enabling");
  CHECK(snn_safe_step(&s, 100, 1, 240 * MS, 0, 1, 1.0f).land, "no land 100 ms after re-enabling");
}

static void test_not_flying(void) {
  snn_safe_t s;
  snn_safe_init(&s);
  for (uint64_t t = 0; t <= 10000 * MS; t += 20 * MS) {
    snn_safe_action_t act = snn_safe_step(&s, 500, 1, t, 0, 0, 0.0f);
    CHECK(!act.land && s.state == SNN_SAFE_IDLE, "acted on the ground at %llu", (unsigned long long)t);
  }
  /* taking off with the link already down: the timer starts with the flight */
  CHECK(!snn_safe_step(&s, 500, 1, 10020 * MS, 0, 1, 0.1f).land, "land at take-off");
  CHECK(s.state == SNN_SAFE_WATCHING, "state %u", s.state);
  CHECK(!snn_safe_step(&s, 500, 1, 10500 * MS, 0, 1, 0.1f).land, "land before landMs of flight");
  CHECK(snn_safe_step(&s, 500, 1, 10520 * MS, 0, 1, 0.1f).land, "no land after landMs of flight");
  /* a flight that ends (not flying) before landMs: no action, and the timer is gone */
  snn_safe_init(&s);
  snn_safe_step(&s, 500, 1, 0, 0, 1, 0.3f);
  snn_safe_step(&s, 500, 1, 400 * MS, 0, 0, 0.0f);
  CHECK(s.state == SNN_SAFE_IDLE && !s.timing, "state %u timing %u", s.state, s.timing);
  CHECK(!snn_safe_step(&s, 500, 1, 600 * MS, 0, 1, 0.3f).land, "the old timer survived the landing");
}

static void test_link_returns(void) {
  /* before landMs: the timer restarts at the next loss */
  snn_safe_t s;
  snn_safe_init(&s);
  snn_safe_step(&s, 500, 1, 0, 0, 1, 1.0f);
  CHECK(!snn_safe_step(&s, 500, 1, 480 * MS, 0, 1, 1.0f).land, "early land");
  snn_safe_step(&s, 500, 1, 500 * MS, 1, 1, 1.0f); /* back, on the very tick it would have landed */
  CHECK(s.state == SNN_SAFE_WATCHING && !s.timing, "state %u timing %u", s.state, s.timing);
  CHECK(!snn_safe_step(&s, 500, 1, 520 * MS, 0, 1, 1.0f).land, "land on the new loss");
  CHECK(!snn_safe_step(&s, 500, 1, 1000 * MS, 0, 1, 1.0f).land, "land 480 ms into the new loss");
  CHECK(snn_safe_step(&s, 500, 1, 1020 * MS, 0, 1, 1.0f).land, "no land 500 ms into the new loss");

  /* during the landing: back to watching, no action (the landing is not cancelled), and only a new
   * loss of landMs commands a new land */
  CHECK(s.state == SNN_SAFE_LANDING, "state %u", s.state);
  for (uint64_t t = 1040 * MS; t < 1400 * MS; t += 20 * MS) {
    CHECK(!snn_safe_step(&s, 500, 1, t, 0, 1, 0.8f).land, "a second land while landing at %llu",
          (unsigned long long)t);
    CHECK(s.state == SNN_SAFE_LANDING, "state %u while landing", s.state);
  }
  snn_safe_action_t act = snn_safe_step(&s, 500, 1, 1400 * MS, 1, 1, 0.7f);
  CHECK(!act.land && s.state == SNN_SAFE_WATCHING, "link back: land %d state %u", act.land, s.state);
  CHECK(!snn_safe_step(&s, 500, 1, 1420 * MS, 0, 1, 0.6f).land, "land at once on the next loss");
  act = snn_safe_step(&s, 500, 1, 1920 * MS, 0, 1, 0.6f);
  CHECK(act.land && s.landings == 2 && near(act.duration_s, 1.5f), "second loss: land %d landings %u %g",
        act.land, s.landings, (double)act.duration_s);
}

static void test_landed_after_loss(void) {
  snn_safe_t s;
  snn_safe_init(&s);
  snn_safe_step(&s, 500, 1, 0, 0, 1, 0.5f);
  CHECK(snn_safe_step(&s, 500, 1, 500 * MS, 0, 1, 0.5f).land, "no land");
  snn_safe_step(&s, 500, 1, 2000 * MS, 0, 1, 0.0f);
  CHECK(s.state == SNN_SAFE_LANDING, "state %u while still flying", s.state);
  snn_safe_step(&s, 500, 1, 4000 * MS, 0, 0, 0.0f);
  CHECK(s.state == SNN_SAFE_LANDED_AFTER_LOSS, "state %u once not flying", s.state);
  /* stays, with or without the link, while on the ground */
  for (uint64_t t = 4020 * MS; t < 6000 * MS; t += 20 * MS) {
    snn_safe_action_t act = snn_safe_step(&s, 500, 1, t, (t / (100 * MS)) % 2, 0, 0.0f);
    CHECK(!act.land && s.state == SNN_SAFE_LANDED_AFTER_LOSS, "state %u at %llu", s.state,
          (unsigned long long)t);
  }
  /* a new flight watches again, with a fresh timer */
  snn_safe_step(&s, 500, 1, 6000 * MS, 0, 1, 0.2f);
  CHECK(s.state == SNN_SAFE_WATCHING, "state %u in the new flight", s.state);
  CHECK(!snn_safe_step(&s, 500, 1, 6480 * MS, 0, 1, 0.2f).land, "stale timer");
  CHECK(snn_safe_step(&s, 500, 1, 6500 * MS, 0, 1, 0.2f).land, "no land in the new flight");
}

static void test_duration(void) {
  const float heights[] = {0.0f, 0.2f, 0.4f, 0.5f, 1.0f, 2.0f, -1.0f};
  const float expected[] = {1.0f, 1.0f, 1.0f, 1.25f, 2.5f, 5.0f, 1.0f};
  for (unsigned i = 0; i < sizeof(heights) / sizeof(heights[0]); ++i) {
    CHECK(near(snn_safe_land_duration(heights[i]), expected[i]), "z %g: %g, want %g", (double)heights[i],
          (double)snn_safe_land_duration(heights[i]), (double)expected[i]);
  }
  CHECK(snn_safe_land_duration(NAN) == 1.0f, "NaN height");
  CHECK(snn_safe_land_duration(INFINITY) == 1.0f, "infinite height");
}

/* arm = 0: a flight that never has the radio link is never landed, however long it flies. */
static void test_no_radio_flight_is_never_landed(void) {
  snn_safe_t s;
  snn_safe_init(&s);
  for (uint64_t t = 0; t <= 600000 * MS; t += 20 * MS) {
    snn_safe_action_t act = snn_safe_step(&s, 500, 0, t, 0, 1, 1.0f);
    CHECK(!act.land, "landed a flight without radio at %llu", (unsigned long long)t);
    CHECK(s.state == SNN_SAFE_UNARMED && !s.armed && !s.timing, "state %u armed %u", s.state, s.armed);
  }
  CHECK(s.landings == 0, "landings %u", s.landings);
}

/* arm = 0: the link up while flying arms the flight; its loss then lands after land_ms, as armed. A link
 * seen only on the ground does not arm the flight that follows; each flight arms anew. */
static void test_first_link_in_flight_arms(void) {
  snn_safe_t s;
  snn_safe_init(&s);
  uint64_t t = 0;
  for (; t < 1000 * MS; t += 20 * MS) snn_safe_step(&s, 500, 0, t, 1, 0, 1.0f); /* link up, on the ground */
  CHECK(s.state == SNN_SAFE_IDLE && !s.armed, "on the ground: state %u armed %u", s.state, s.armed);
  for (; t < 3000 * MS; t += 20 * MS) snn_safe_step(&s, 500, 0, t, 0, 1, 1.0f); /* takes off, no link */
  CHECK(s.state == SNN_SAFE_UNARMED && s.landings == 0, "no link in flight: state %u", s.state);
  snn_safe_step(&s, 500, 0, t, 1, 1, 1.0f); /* the first link up in flight */
  CHECK(s.state == SNN_SAFE_WATCHING && s.armed, "first link: state %u armed %u", s.state, s.armed);
  t += 20 * MS;
  const uint64_t lost = t;
  int lands = 0;
  for (; t <= lost + 520 * MS; t += 20 * MS) lands += snn_safe_step(&s, 500, 0, t, 0, 1, 1.0f).land;
  CHECK(lands == 1 && s.state == SNN_SAFE_LANDING, "armed flight: %d lands, state %u", lands, s.state);
  for (; t <= lost + 3000 * MS; t += 20 * MS) snn_safe_step(&s, 500, 0, t, 0, 0, 0.0f); /* landed */
  CHECK(s.state == SNN_SAFE_LANDED_AFTER_LOSS && !s.armed, "after: state %u armed %u", s.state, s.armed);
  for (; t <= lost + 60000 * MS; t += 20 * MS) {
    CHECK(!snn_safe_step(&s, 500, 0, t, 0, 1, 1.0f).land, "the next flight, without radio, was landed");
  }
  CHECK(s.state == SNN_SAFE_UNARMED && s.landings == 1, "next flight: state %u", s.state);
}

/* arm = 1 (the ground station's explicit arming): a flight whose link is down from its start is landed
 * land_ms after take-off; arm back to 0 mid-flight keeps the flight armed until it ends. */
static void test_explicit_arm(void) {
  snn_safe_t s;
  snn_safe_init(&s);
  snn_safe_step(&s, 500, 1, 1000 * MS, 0, 1, 1.0f);
  CHECK(s.state == SNN_SAFE_WATCHING && s.armed, "arm 1: state %u armed %u", s.state, s.armed);
  CHECK(!snn_safe_step(&s, 500, 0, 1499 * MS, 0, 1, 1.0f).land, "landed early");
  CHECK(snn_safe_step(&s, 500, 0, 1500 * MS, 0, 1, 1.0f).land, "no land with arm set at take-off");
}

/* arm = 0: crtpIsConnected() reads up for the first second after boot with no packet ever; a flight
 * that takes off then (an on-board sequence) is not armed by it, and is never landed when it reads down.
 * A link up from 1 s on is a real packet and arms the flight. */
static void test_boot_second_is_no_evidence_of_a_link(void) {
  snn_safe_t s;
  snn_safe_init(&s);
  uint64_t t = 0;
  for (; t < 300 * MS; t += 20 * MS) snn_safe_step(&s, 500, 0, t, 1, 0, 0.0f); /* booting */
  for (; t < 1000 * MS; t += 20 * MS) {
    snn_safe_step(&s, 500, 0, t, 1, 1, 0.5f); /* flying, "up" only by the boot artefact */
    CHECK(s.state == SNN_SAFE_UNARMED && !s.armed, "armed by the boot second at %llu", (unsigned long long)t);
  }
  for (; t <= 30000 * MS; t += 20 * MS) {
    CHECK(!snn_safe_step(&s, 500, 0, t, 0, 1, 1.0f).land, "an on-board flight was landed at %llu",
          (unsigned long long)t);
  }
  CHECK(s.state == SNN_SAFE_UNARMED && s.landings == 0, "state %u landings %u", s.state, s.landings);
  snn_safe_step(&s, 500, 0, t, 1, 1, 1.0f); /* a real packet, after the first second */
  CHECK(s.state == SNN_SAFE_WATCHING && s.armed, "a real link: state %u armed %u", s.state, s.armed);
}

int main(void) {
  test_timing_edges();
  test_disabled();
  test_not_flying();
  test_link_returns();
  test_landed_after_loss();
  test_duration();
  test_no_radio_flight_is_never_landed();
  test_first_link_in_flight_arms();
  test_explicit_arm();
  test_boot_second_is_no_evidence_of_a_link();
  printf("test_snn_failsafe: %d checks, %d failures\n", checks, failures);
  return failures == 0 ? 0 : 1;
}
