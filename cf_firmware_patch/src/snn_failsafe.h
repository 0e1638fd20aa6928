/*
 * snn_failsafe: lands the Crazyflie when the radio link is lost in flight. Pure C99: no firmware, RTOS or
 * I/O dependency, so the same file runs in the Crazyflie (a small task of snn_teensy_deck.c), in the host
 * test and, as build/libsnnfailsafe.so, in the Python simulator (groundstation/sim/firmware/failsafe.py).
 *
 * Why: the stock firmware's commander watchdog (level out after 500 ms, motors off after 2 s without a
 * setpoint) only acts on low-level setpoints. A flight under the high-level commander keeps hovering at
 * its last goal forever when the ground can no longer send `land`.
 *
 * Only for the flights that need it: a flight is landed by the failsafe only once it is armed, and a
 * flight arms itself when the radio link is up while it flies (the first radio packet in flight: it is
 * run from the ground), or when the ground station asks for it (arm = 1, the parameter snn_safe.arm).
 * A Crazyflie that flies with no radio at all (an on-board app, a mission started on the Crazyflie
 * itself) is never landed by it.
 *
 * Inputs, every tick (10-100 Hz; the driver ticks at 50 Hz): the time (us, one monotonic clock), whether
 * the radio link is up (the firmware's crtpIsConnected(): a radio packet from the ground within the last
 * CONFIG_RADIO_ACTIVITY_TIMEOUT_MS, 1000 ms by default; cflib polls the radio with empty packets while
 * connected, so silence means the link is gone), whether the Crazyflie is flying (supervisorIsFlying())
 * and its height z (m, stateEstimate.z), land_ms (the parameter snn_safe.landMs; 0 disables) and arm
 * (the parameter snn_safe.arm: 1 arms every flight, 0 leaves arming to the radio link).
 *
 * Rule, per tick:
 *   land_ms == 0                      -> IDLE, no action (the failsafe is off)
 *   IDLE, UNARMED or WATCHING:
 *     not flying                      -> IDLE (the flight's arming is cleared)
 *     flying, link up or arm          -> the flight is armed (until it ends); "link up" counts only
 *                                        from SNN_SAFE_LINK_EVIDENCE_US after boot (see below)
 *     flying, not armed               -> UNARMED, no action, no timer
 *     flying, link up                 -> WATCHING (the down timer is cleared)
 *     flying, link down since t_down  -> WATCHING; once now - t_down >= land_ms: LANDING and the action
 *                                        "land", issued on this tick only:
 *                                        relax the commander's priority (so the high-level commander is
 *                                        in charge, whoever flew), then a high-level land to z = 0 over
 *                                          T = max(z / 0.4 m/s, 1 s)   (the ground station's landing rule;
 *                                                                       z not finite: 1 s)
 *   LANDING (latched: no second land is commanded):
 *     not flying                      -> LANDED_AFTER_LOSS
 *     link up again                   -> WATCHING; the landing is NOT cancelled: the high-level commander
 *                                        goes on landing until the ground commands otherwise
 *   LANDED_AFTER_LOSS: stays while not flying (so a ground station that reconnects can read why the
 *     flight ended); flying again -> a new flight: UNARMED or WATCHING as above, with a fresh timer.
 *
 * t_down is the first tick at which the Crazyflie was flying with the link down; not flying or a link up
 * clears it. With crtpIsConnected's own timeout the land is commanded 1000 ms + land_ms after the last
 * packet from the ground (default land_ms 500: 1.5 s).
 */
#ifndef SNN_FAILSAFE_H
#define SNN_FAILSAFE_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define SNN_SAFE_LAND_SPEED_MPS 0.4f  /* the ground station's landing speed (docs/flight-tests.md) */
#define SNN_SAFE_MIN_LAND_S 1.0f      /* and its shortest landing */
#define SNN_SAFE_DEFAULT_LAND_MS 500u /* snn_safe.landMs at boot */
/* crtpIsConnected() compares the tick with lastPacketTick, which starts at 0: for the first
 * CONFIG_RADIO_ACTIVITY_TIMEOUT_MS (1000 ms by default) after boot it reads up with no packet at all.
 * Only from then on is "link up" evidence of a radio packet, so only then does it arm a flight (an
 * on-board sequence that takes off in the first second is not armed by that artefact). The clock is
 * the firmware's time since boot. */
#define SNN_SAFE_LINK_EVIDENCE_US 1000000u

/* As logged in snn_safe.state. */
typedef enum {
  SNN_SAFE_IDLE = 0,              /* not flying, or the failsafe is off (landMs = 0) */
  SNN_SAFE_WATCHING = 1,          /* flying: watching the link */
  SNN_SAFE_LANDING = 2,           /* the link was lost for landMs: landing was commanded */
  SNN_SAFE_LANDED_AFTER_LOSS = 3, /* on the ground after a failsafe landing */
  SNN_SAFE_UNARMED = 4,           /* flying, not armed: no radio link yet in this flight, arm = 0 */
} snn_safe_state_t;

typedef struct {
  uint8_t state;          /* snn_safe_state_t */
  uint8_t timing;         /* 1 while flying with the link down: down_since_us is valid */
  uint64_t down_since_us; /* first tick flying with the link down */
  uint32_t landings;      /* failsafe landings commanded since boot */
  float last_land_s;      /* duration of the newest commanded landing */
  uint8_t armed;          /* 1 once this flight has had the radio link up, or arm was 1 while it flew */
} snn_safe_t;

typedef struct {
  uint8_t land;     /* 1: relax the commander's priority, then high-level land to z = 0 over duration_s */
  float duration_s; /* T = max(z / 0.4 m/s, 1 s) */
} snn_safe_action_t;

void snn_safe_init(snn_safe_t *safe);

/* max(height / SNN_SAFE_LAND_SPEED_MPS, SNN_SAFE_MIN_LAND_S); a non-finite height gives the minimum. */
float snn_safe_land_duration(float height_m);

/* One tick of the rule above; arm, link_up and flying are 0/1. */
snn_safe_action_t snn_safe_step(snn_safe_t *safe, uint16_t land_ms, uint8_t arm, uint64_t now_us, uint8_t link_up,
                                uint8_t flying, float height_m);

/* For the ctypes wrapper: lets Python check it was built against the same struct. */
uint32_t snn_safe_sizeof(void);

#ifdef __cplusplus
}
#endif

#endif /* SNN_FAILSAFE_H */
