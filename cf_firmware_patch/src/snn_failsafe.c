/* snn_failsafe.c: the link-loss landing rule; snn_failsafe.h has the rule and its reasons. */
#include "snn_failsafe.h"

#include <string.h>

void snn_safe_init(snn_safe_t *safe) {
  memset(safe, 0, sizeof(*safe));
  safe->state = SNN_SAFE_IDLE;
}

float snn_safe_land_duration(float height_m) {
  /* NaN fails the comparison; +inf is not finite either: both land over the minimum. */
  const float at_speed = height_m / SNN_SAFE_LAND_SPEED_MPS;
  if (!(at_speed > SNN_SAFE_MIN_LAND_S) || at_speed > 3.0e38f) return SNN_SAFE_MIN_LAND_S;
  return at_speed;
}

snn_safe_action_t snn_safe_step(snn_safe_t *safe, uint16_t land_ms, uint8_t arm, uint64_t now_us, uint8_t link_up,
                                uint8_t flying, float height_m) {
  snn_safe_action_t action = {0, 0.0f};
  if (!flying) safe->armed = 0; /* each flight arms itself anew */
  if (land_ms == 0) {
    safe->state = SNN_SAFE_IDLE;
    safe->timing = 0;
    return action;
  }
  if (safe->state == SNN_SAFE_LANDING) {
    if (!flying) {
      safe->state = SNN_SAFE_LANDED_AFTER_LOSS;
    } else if (link_up) {
      safe->state = SNN_SAFE_WATCHING; /* the landing goes on: the ground decides what comes next */
    }
    safe->timing = 0;
    return action;
  }
  if (!flying) {
    if (safe->state != SNN_SAFE_LANDED_AFTER_LOSS) safe->state = SNN_SAFE_IDLE;
    safe->timing = 0;
    return action;
  }
  if ((link_up && now_us >= SNN_SAFE_LINK_EVIDENCE_US) || arm) safe->armed = 1;
  if (!safe->armed) {
    safe->state = SNN_SAFE_UNARMED; /* no radio in this flight so far: nothing to watch */
    safe->timing = 0;
    return action;
  }
  if (safe->state != SNN_SAFE_WATCHING) {
    safe->state = SNN_SAFE_WATCHING; /* a new flight, or its first link: a fresh timer */
    safe->timing = 0;
  }
  if (link_up) {
    safe->timing = 0;
    return action;
  }
  if (!safe->timing) {
    safe->timing = 1;
    safe->down_since_us = now_us;
  }
  if (now_us - safe->down_since_us >= (uint64_t)land_ms * 1000u) {
    safe->state = SNN_SAFE_LANDING;
    safe->timing = 0;
    safe->landings++;
    action.land = 1;
    action.duration_s = snn_safe_land_duration(height_m);
    safe->last_land_s = action.duration_s;
  }
  return action;
}

uint32_t snn_safe_sizeof(void) { return (uint32_t)sizeof(snn_safe_t); }
