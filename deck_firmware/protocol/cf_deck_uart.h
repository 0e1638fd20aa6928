/*
 * Crazyflie <-> SNN deck UART protocol, version 1: the one definition shared by the deck firmware, the
 * Crazyflie firmware patch and (through tests that compare bytes) the Python mirror.
 * The document is docs/uart-protocol.md; a layout change bumps CFDECK_VERSION.
 *
 * Header-only C99 (also valid C++): encoders and decoders work on byte arrays, never on packed structs,
 * so the layout does not depend on the compiler. No allocation, no globals.
 *
 * Frame = SYNC | hdr | seq | x | payload | crc16
 *   SYNC  0xA5
 *   hdr   (version << 4) | type         type 1 = request (Crazyflie -> deck), 2 = reply (deck -> Crazyflie)
 *   seq   u8, the request's sequence number; a reply carries the number of the request it answers
 *   x     request: flags (bit 0 armed with thrust > 0); reply: status (see CFDECK_STATUS_*)
 *   payload  little-endian int16 values
 *            request: setpoint roll, pitch, yaw; measured rate roll, pitch, yaw  (0.1 deg/s units)
 *            reply:   roll P, I, D; pitch P, I, D; yaw P, I, D                (rate-PID command units)
 *   crc16 CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, no final xor) over hdr..payload,
 *         little-endian
 * Request: 18 bytes, reply: 24 bytes. At 460800 baud (8N1) a reply takes 521 us: 26 % of a 2 ms period.
 */
#ifndef CF_DECK_UART_H
#define CF_DECK_UART_H

#include <stdint.h>
#include <string.h>

#define CFDECK_SYNC 0xA5u
#define CFDECK_VERSION 1u
#define CFDECK_TYPE_REQUEST 1u
#define CFDECK_TYPE_REPLY 2u
#define CFDECK_REQUEST_LEN 18u
#define CFDECK_REPLY_LEN 24u
#define CFDECK_MAX_FRAME_LEN 24u
#define CFDECK_BAUD_DEFAULT 460800u

/* Request flags */
#define CFDECK_FLAG_ARMED 0x01u /* armed and thrust > 0: the network runs; otherwise the deck resets it */

/* Reply status bits */
#define CFDECK_STATUS_RUNNING 0x01u     /* network ran this step with loaded weights */
#define CFDECK_STATUS_RESET 0x02u       /* network state was reset this step (disarmed, thrust 0, link lost) */
#define CFDECK_STATUS_DEFAULT_WTS 0x04u /* running the compiled-in default weights (no valid flash slot) */
#define CFDECK_STATUS_BYPASS 0x08u      /* deck in bypass/standby: terms are zero, use the onboard PID */
#define CFDECK_STATUS_SATURATED 0x10u   /* at least one term was clipped to int16 */
#define CFDECK_STATUS_OVERRUN 0x20u     /* the previous step missed its deadline */

/* Units on the wire */
#define CFDECK_RATE_UNITS_PER_DPS 10 /* int16 rates in 0.1 deg/s: +-3276.7 deg/s */

typedef struct {
  uint8_t seq;
  uint8_t flags;
  int16_t setpoint[3]; /* roll, pitch, yaw rate setpoints, 0.1 deg/s */
  int16_t measured[3]; /* roll, pitch, yaw rates as the rate loop uses them (pitch = -gyro.y), 0.1 deg/s */
} cfdeck_request_t;

typedef struct {
  uint8_t seq;
  uint8_t status;
  int16_t terms[9]; /* roll P, I, D, pitch P, I, D, yaw P, I, D in rate-PID command units */
} cfdeck_reply_t;

static inline uint16_t cfdeck_crc16(const uint8_t *data, uint32_t len) {
  uint16_t crc = 0xFFFFu;
  for (uint32_t i = 0; i < len; ++i) {
    crc ^= (uint16_t)((uint16_t)data[i] << 8);
    for (int bit = 0; bit < 8; ++bit) {
      crc = (crc & 0x8000u) ? (uint16_t)((crc << 1) ^ 0x1021u) : (uint16_t)(crc << 1);
    }
  }
  return crc;
}

static inline void cfdeck_put_i16(uint8_t *p, int16_t v) {
  uint16_t u = (uint16_t)v;
  p[0] = (uint8_t)(u & 0xFFu);
  p[1] = (uint8_t)(u >> 8);
}

static inline int16_t cfdeck_get_i16(const uint8_t *p) {
  return (int16_t)(uint16_t)((uint16_t)p[0] | ((uint16_t)p[1] << 8));
}

/* Saturating conversion of a float to int16 with round-half-to-even, NaN -> 0. Shared so that both sides
 * quantise identically (the parity tests compare what the wire carries). */
static inline int16_t cfdeck_sat_i16(float v) {
  if (!(v == v)) return 0;
  if (v >= 32767.0f) return 32767;
  if (v <= -32768.0f) return -32768;
  /* Round half to even without libm: nearest integer by truncation, then fix up. */
  int32_t t = (int32_t)v; /* toward zero */
  float frac = v - (float)t;
  if (frac > 0.5f || (frac == 0.5f && (t & 1))) t += 1;
  else if (frac < -0.5f || (frac == -0.5f && (t & 1))) t -= 1;
  return (int16_t)t;
}

static inline int16_t cfdeck_rate_to_wire(float deg_per_s) {
  return cfdeck_sat_i16(deg_per_s * (float)CFDECK_RATE_UNITS_PER_DPS);
}

static inline float cfdeck_rate_from_wire(int16_t v) {
  return (float)v / (float)CFDECK_RATE_UNITS_PER_DPS;
}

static inline void cfdeck_finish(uint8_t *frame, uint32_t len) {
  uint16_t crc = cfdeck_crc16(frame + 1, len - 3u);
  frame[len - 2u] = (uint8_t)(crc & 0xFFu);
  frame[len - 1u] = (uint8_t)(crc >> 8);
}

/* Writes CFDECK_REQUEST_LEN bytes. */
static inline void cfdeck_encode_request(const cfdeck_request_t *req, uint8_t out[CFDECK_REQUEST_LEN]) {
  out[0] = CFDECK_SYNC;
  out[1] = (uint8_t)((CFDECK_VERSION << 4) | CFDECK_TYPE_REQUEST);
  out[2] = req->seq;
  out[3] = req->flags;
  for (int i = 0; i < 3; ++i) cfdeck_put_i16(out + 4 + 2 * i, req->setpoint[i]);
  for (int i = 0; i < 3; ++i) cfdeck_put_i16(out + 10 + 2 * i, req->measured[i]);
  cfdeck_finish(out, CFDECK_REQUEST_LEN);
}

/* Writes CFDECK_REPLY_LEN bytes. */
static inline void cfdeck_encode_reply(const cfdeck_reply_t *rep, uint8_t out[CFDECK_REPLY_LEN]) {
  out[0] = CFDECK_SYNC;
  out[1] = (uint8_t)((CFDECK_VERSION << 4) | CFDECK_TYPE_REPLY);
  out[2] = rep->seq;
  out[3] = rep->status;
  for (int i = 0; i < 9; ++i) cfdeck_put_i16(out + 4 + 2 * i, rep->terms[i]);
  cfdeck_finish(out, CFDECK_REPLY_LEN);
}

/* Decoders take a complete, CRC-checked frame (from the parser below). */
static inline void cfdeck_decode_request(const uint8_t *frame, cfdeck_request_t *req) {
  req->seq = frame[2];
  req->flags = frame[3];
  for (int i = 0; i < 3; ++i) req->setpoint[i] = cfdeck_get_i16(frame + 4 + 2 * i);
  for (int i = 0; i < 3; ++i) req->measured[i] = cfdeck_get_i16(frame + 10 + 2 * i);
}

static inline void cfdeck_decode_reply(const uint8_t *frame, cfdeck_reply_t *rep) {
  rep->seq = frame[2];
  rep->status = frame[3];
  for (int i = 0; i < 9; ++i) rep->terms[i] = cfdeck_get_i16(frame + 4 + 2 * i);
}

/*
 * Streaming parser: feed bytes one at a time; it resynchronises after any garbage by rescanning the
 * bytes it buffered for the next SYNC, so a frame that starts inside a rejected one is still found.
 * It accepts only frames of `want_type` (a deck parses requests, the Crazyflie parses replies).
 * Counters account for every byte: each byte fed ends up in exactly one of bytes_in_frames or
 * bytes_dropped (or is still buffered: len).
 */
typedef struct {
  uint8_t buf[CFDECK_MAX_FRAME_LEN];
  uint8_t len;
  uint8_t want_type;
  uint32_t frames_ok;
  uint32_t crc_errors;
  uint32_t header_errors; /* wrong version or type after a SYNC */
  uint32_t bytes_dropped;
  uint32_t bytes_in_frames;
} cfdeck_parser_t;

static inline void cfdeck_parser_init(cfdeck_parser_t *p, uint8_t want_type) {
  memset(p, 0, sizeof(*p));
  p->want_type = want_type;
}

static inline uint32_t cfdeck_frame_len(uint8_t type) {
  return type == CFDECK_TYPE_REQUEST ? CFDECK_REQUEST_LEN : CFDECK_REPLY_LEN;
}

/* Drop the first buffered byte and shift to the next SYNC (or empty the buffer). */
static inline void cfdeck_parser_skip(cfdeck_parser_t *p) {
  uint8_t start = 1;
  while (start < p->len && p->buf[start] != CFDECK_SYNC) ++start;
  p->bytes_dropped += start;
  memmove(p->buf, p->buf + start, (size_t)(p->len - start));
  p->len = (uint8_t)(p->len - start);
}

/*
 * Returns 1 when `byte` completes a valid frame, which is then copied to `frame_out` (at least
 * CFDECK_MAX_FRAME_LEN bytes); 0 otherwise.
 */
static inline int cfdeck_parser_feed(cfdeck_parser_t *p, uint8_t byte, uint8_t *frame_out) {
  if (p->len == 0 && byte != CFDECK_SYNC) {
    p->bytes_dropped++;
    return 0;
  }
  p->buf[p->len++] = byte;
  for (;;) {
    if (p->len < 2) return 0;
    uint8_t hdr = p->buf[1];
    if ((hdr >> 4) != CFDECK_VERSION || (hdr & 0x0Fu) != p->want_type) {
      p->header_errors++;
      cfdeck_parser_skip(p);
      continue;
    }
    uint32_t need = cfdeck_frame_len(p->want_type);
    if (p->len < need) return 0;
    uint16_t crc = (uint16_t)(p->buf[need - 2u] | (p->buf[need - 1u] << 8));
    if (cfdeck_crc16(p->buf + 1, need - 3u) != crc) {
      p->crc_errors++;
      cfdeck_parser_skip(p);
      continue;
    }
    memcpy(frame_out, p->buf, need);
    p->frames_ok++;
    p->bytes_in_frames += need;
    p->len = 0;
    return 1;
  }
}

#endif /* CF_DECK_UART_H */
