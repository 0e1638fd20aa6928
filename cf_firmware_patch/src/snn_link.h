/*
 * snn_link: the freshness and fallback logic that decides, every rate-loop period, whether the SNN deck's
 * torques or the stock rate PID's drive the mixer. Pure C99: no firmware, RTOS or I/O dependency, so the
 * same file runs in the Crazyflie (through snn_teensy_deck.c), in the host tests and, as
 * build/libsnnlink.so, in the Python simulator (groundstation/sim/snn_link.py).
 *
 * Time is in microseconds on one monotonic clock (uint64_t); every call passes `now_us` explicitly.
 *
 * Per period n the caller does, in this order:
 *   snn_link_on_request_sent(seq_n, t_n)      the request with the period's setpoints and rates went out
 *   snn_link_select(pid, err, armed, t_n, out) which torques to apply this period
 * and, whenever the deck's reply frame is complete (any time, any task):
 *   snn_link_on_reply(&reply, t_rx)
 *
 * On time: a reply is accepted only while it answers the current request (the newest sent); a reply
 * that arrives after the next request went out is late (counted in stale_replies) and never used, and a
 * request that stops being current unanswered counts as a timeout (once the deck has answered at all).
 *
 * Fresh reply: the accepted reply r is fresh at select time t when
 *   r.seq == seq_n  and r arrived after request n was sent,   or
 *   r.seq == seq_n-1 and r arrived after request n-1 was sent   (the normal case: the deck answers
 *                                                                within the period it was asked in),
 * and t - t_rx(r) <= max_age_us. The arrival-time condition keeps an old reply from matching again after
 * the 8-bit sequence number wraps. Hence a deck that stops answering after request k loses authority
 * at period k+2: at most two periods (4 ms at 500 Hz) after the last reply it sent, whatever the phase
 * of the failure, and a deck that answers one period late never drives.
 *
 * Usable reply: fresh, deck status has RUNNING and not BYPASS, and for every enabled axis a
 *   tau_a = gain * (P_a + I_a + D_a)
 * that is finite with |tau_a| <= torque_limit.
 *
 * Authority: good_streak counts consecutive periods with a usable reply (reset to 0 by any other
 * period). The SNN drives the enabled axes only while good_streak >= recover_after, the master switch
 * is on and the tracking monitor has not tripped; otherwise the stock PID's output is applied. The PID
 * runs every period regardless, so switching in either direction meets a warm controller.
 *
 * Tracking monitor (track_err_max > 0): while the SNN drives, an axis whose |setpoint - rate| exceeds
 * track_err_max for track_err_periods consecutive periods trips the monitor. A trip is latched: it is
 * cleared by disarming (armed = 0) or by switching the SNN off (enable = 0).
 */
#ifndef SNN_LINK_H
#define SNN_LINK_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define SNN_LINK_AXES 3
#define SNN_LINK_TERMS 9 /* roll P, I, D, pitch P, I, D, yaw P, I, D */

#define SNN_AXIS_ROLL 0x01u
#define SNN_AXIS_PITCH 0x02u
#define SNN_AXIS_YAW 0x04u

/* Deck status bits this logic reads; the values are those of cf_deck_uart.h (CFDECK_STATUS_*). */
#define SNN_LINK_DECK_RUNNING 0x01u
#define SNN_LINK_DECK_BYPASS 0x08u

/* Link status, as logged in snn_link.status. */
typedef enum {
  SNN_LINK_NO_DECK = 0,    /* no valid reply frame has ever arrived */
  SNN_LINK_OK = 1,         /* usable replies for recover_after periods: the SNN may drive */
  SNN_LINK_TIMEOUT = 2,    /* the deck answered before, but there is no fresh reply this period */
  SNN_LINK_RECOVERING = 3, /* usable replies, still counting up to recover_after */
  SNN_LINK_BAD_DATA = 4,   /* the fresh reply is not finite or exceeds torque_limit */
  SNN_LINK_DECK_IDLE = 5,  /* the deck answers but is not running the network (reset, bypass) */
  SNN_LINK_TRACKING = 6,   /* tripped by the rate tracking error (latched) */
  SNN_LINK_NOT_PID = 7,    /* the controller in force is not the PID: the SNN, a hook in the PID, never drives */
} snn_link_status_t;

/* What snn_link_on_reply did with a reply. */
typedef enum {
  SNN_REPLY_ACCEPTED = 0,  /* answers the current request: now the reply held */
  SNN_REPLY_STALE = 1,     /* late: answers a request that is no longer the current one */
  SNN_REPLY_DUPLICATE = 2, /* a second reply to a request that was already answered */
} snn_reply_verdict_t;

typedef struct {
  uint8_t seq;
  uint8_t status;                /* the deck's status byte (CFDECK_STATUS_*) */
  float terms[SNN_LINK_TERMS];   /* rate-PID command units; floats so a simulated deck can send NaN */
} snn_reply_t;

typedef struct {
  uint8_t enable;             /* master switch: 0 = PID only */
  uint8_t axis_mask;          /* SNN_AXIS_* the SNN may drive (yaw stays on the PID unless set) */
  float gain;                 /* output gain on P + I + D */
  float torque_limit;         /* a torque beyond +-limit rejects the reply */
  uint16_t recover_after;     /* consecutive usable periods before the SNN drives (>= 1) */
  float track_err_max;        /* deg/s; 0 disables the tracking monitor */
  uint16_t track_err_periods; /* periods above track_err_max that trip the monitor (>= 1) */
  uint32_t max_age_us;        /* a reply older than this is never used */
} snn_link_config_t;

typedef struct {
  snn_link_config_t cfg;

  /* the two newest requests */
  uint8_t cur_seq, prev_seq;
  uint64_t cur_sent_us, prev_sent_us;
  uint8_t cur_answered, prev_answered;
  uint8_t requests_sent; /* saturates at 2 */

  /* the newest accepted reply */
  uint8_t have_reply;
  snn_reply_t reply;
  uint64_t reply_rx_us;
  uint8_t ever_seen;

  uint16_t good_streak;
  uint16_t track_over;
  uint8_t track_tripped;

  /* outputs of the last snn_link_select, for logging */
  float snn_torque[SNN_LINK_AXES]; /* gain * (P + I + D) of the reply used (0 when none) */
  float terms[SNN_LINK_TERMS];     /* the deck's terms of that reply (0 when none) */
  float applied[SNN_LINK_AXES];
  uint8_t active_mask; /* axes the SNN drove */
  uint8_t status;      /* snn_link_status_t */
  uint8_t deck_status; /* status byte of the newest accepted reply */
  uint32_t rtt_us;     /* request sent -> reply received, of the newest accepted reply */

  /* counters (wrap at 2^32) */
  uint32_t bad_frames;        /* CRC or header errors reported by the parser */
  uint32_t timeouts;          /* requests not answered on time (counted once the deck has answered) */
  uint32_t stale_replies;     /* replies dropped as late or answering an older request */
  uint32_t duplicate_replies; /* replies dropped as duplicates */
  uint32_t rejected;          /* periods whose fresh reply was not finite or out of limits */
  uint32_t fallbacks;         /* transitions from SNN authority back to the PID */
} snn_link_t;

/* Defaults: off, roll and pitch, gain 1, limit 32767, recover after 10, no tracking monitor, 4 ms. */
void snn_link_default_config(snn_link_config_t *cfg);

void snn_link_init(snn_link_t *link, const snn_link_config_t *cfg);

void snn_link_on_request_sent(snn_link_t *link, uint8_t seq, uint64_t now_us);

snn_reply_verdict_t snn_link_on_reply(snn_link_t *link, const snn_reply_t *reply, uint64_t now_us);

void snn_link_on_bad_frames(snn_link_t *link, uint32_t count);

/*
 * pid_out: the stock rate PID's roll, pitch, yaw output this period; rate_error: setpoint - measured rate
 * (deg/s, the rate PID's own inputs); armed: thrust > 0. Writes the torques to apply to applied_out and
 * returns the mask of axes the SNN drove (0: all PID).
 */
uint8_t snn_link_select(snn_link_t *link, const float pid_out[SNN_LINK_AXES],
                        const float rate_error[SNN_LINK_AXES], uint8_t armed, uint64_t now_us,
                        float applied_out[SNN_LINK_AXES]);

/* For the ctypes wrapper: lets Python check it was built against the same struct. */
uint32_t snn_link_sizeof(void);

/* The controller in force (after auto-select) is not the PID: the rate hook is not called at all, so the
 * link reports SNN_LINK_NOT_PID and no active axis. The hook's next call (the PID back in force)
 * overwrites both. Called by the driver's own task; is_pid is 0/1. */
void snn_link_note_controller(snn_link_t *link, uint8_t is_pid);

#ifdef __cplusplus
}
#endif

#endif /* SNN_LINK_H */
