/*
 * snn_rate_hook.h: the one call the patched controller_pid.c makes into the SNN deck driver.
 */
#ifndef SNN_RATE_HOOK_H
#define SNN_RATE_HOOK_H

#include <stdint.h>

/*
 * Called once per attitude period (500 Hz) right after the stock rate PID ran, with that PID's own
 * inputs: rate setpoints and measured rates in deg/s (pitch already negated: -gyro.y), and the thrust
 * command. On entry *roll, *pitch, *yaw hold the PID's output (before the controller negates yaw); on
 * return they hold the torques to apply: the deck's where its reply is fresh and valid, else unchanged.
 * Never blocks: the request is queued for the deck task and the newest reply already received is used.
 */
void snnRateHookApply(float rollRateDesired, float pitchRateDesired, float yawRateDesired,
                      float rollRateActual, float pitchRateActual, float yawRateActual, float thrust,
                      int16_t *roll, int16_t *pitch, int16_t *yaw);

#endif /* SNN_RATE_HOOK_H */
