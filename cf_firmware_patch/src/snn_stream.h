/*
 * snn_stream.h: the training-data stream on the CRTP app channel (port 13, channel 2), version 1.
 * The one C definition; the document is docs/appchannel-stream.md and the Python decoder is
 * neurocf_common/protocols/appstream.py (tested byte for byte against this encoder).
 *
 * Every rate-loop period (500 Hz) contributes one sample: the rate setpoints and the measured rates exactly
 * as the stock rate PID receives them (pitch = -gyro.y), and a flags byte. Two consecutive samples make a
 * 29-byte packet (APPCHANNEL_MTU is 30), so the stream costs 250 packets/s.
 *
 * Packet, little-endian:
 *   byte 0      header: (SNN_STREAM_VERSION << 4) | number of samples (2)
 *   bytes 1-2   u16 index of the first sample: rate-loop periods since boot, modulo 65536
 *   13 bytes per sample:
 *     u8        flags: bit 0 armed (thrust > 0); bits 1-3 the SNN drove roll, pitch, yaw this period
 *     3 x i16   rate setpoint roll, pitch, yaw   (0.1 deg/s, saturating, round half to even)
 *     3 x i16   measured rate roll, pitch, yaw   (0.1 deg/s, pitch = -gyro.y)
 * Samples in one packet have consecutive indices; a receiver counts lost samples from index gaps.
 *
 * The stream does not carry the PID's or the SNN's terms: the reference rate PID recomputes its terms
 * from setpoints and rates (given an unbroken stream from the last reset, marked by armed = 0), and the
 * SNN's terms are logged at 500 Hz on the µSD card (cf_firmware_patch/usd/config.txt) when needed.
 *
 * Header-only C99; needs cf_deck_uart.h for the shared int16 quantisation (cfdeck_rate_to_wire).
 */
#ifndef SNN_STREAM_H
#define SNN_STREAM_H

#include <stdint.h>
#include <string.h>

#include "cf_deck_uart.h"

#define SNN_STREAM_VERSION 1u
#define SNN_STREAM_PORT 13u
#define SNN_STREAM_CHANNEL 2u
#define SNN_STREAM_SAMPLES_PER_PACKET 2u
#define SNN_STREAM_HEADER_LEN 3u
#define SNN_STREAM_SAMPLE_LEN 13u
#define SNN_STREAM_PACKET_LEN (SNN_STREAM_HEADER_LEN + SNN_STREAM_SAMPLES_PER_PACKET * SNN_STREAM_SAMPLE_LEN)

#define SNN_STREAM_FLAG_ARMED 0x01u
#define SNN_STREAM_FLAG_SNN_ROLL 0x02u
#define SNN_STREAM_FLAG_SNN_PITCH 0x04u
#define SNN_STREAM_FLAG_SNN_YAW 0x08u

typedef struct {
  uint8_t flags;
  int16_t setpoint[3]; /* 0.1 deg/s */
  int16_t measured[3]; /* 0.1 deg/s */
} snn_stream_sample_t;

typedef struct {
  uint8_t buf[SNN_STREAM_PACKET_LEN];
  uint8_t count;       /* samples in buf */
  uint16_t next_index; /* index the next sample must have to join buf */
  uint32_t discarded;  /* samples thrown away because the sequence broke inside a packet */
} snn_stream_packer_t;

static inline void snn_stream_init(snn_stream_packer_t *p) { memset(p, 0, sizeof(*p)); }

/* Builds a sample from the rate PID's inputs (deg/s) and the SNN's active-axis mask. */
static inline void snn_stream_make_sample(snn_stream_sample_t *s, const float setpoint_dps[3],
                                          const float measured_dps[3], int armed, uint8_t snn_axes) {
  s->flags = (uint8_t)((armed ? SNN_STREAM_FLAG_ARMED : 0u) | ((snn_axes & 0x07u) << 1));
  for (int i = 0; i < 3; ++i) {
    s->setpoint[i] = cfdeck_rate_to_wire(setpoint_dps[i]);
    s->measured[i] = cfdeck_rate_to_wire(measured_dps[i]);
  }
}

/*
 * Adds the sample with period index `index`. Returns 1 when a packet is complete, then copied to `out`
 * (SNN_STREAM_PACKET_LEN bytes); 0 otherwise. A sample that does not follow the buffered one starts a new
 * packet: the buffered samples are discarded (the receiver sees the gap in the indices).
 */
static inline int snn_stream_push(snn_stream_packer_t *p, uint16_t index, const snn_stream_sample_t *s,
                                  uint8_t out[SNN_STREAM_PACKET_LEN]) {
  if (p->count > 0 && index != p->next_index) {
    p->discarded += p->count;
    p->count = 0;
  }
  if (p->count == 0) {
    p->buf[0] = (uint8_t)((SNN_STREAM_VERSION << 4) | SNN_STREAM_SAMPLES_PER_PACKET);
    p->buf[1] = (uint8_t)(index & 0xFFu);
    p->buf[2] = (uint8_t)(index >> 8);
  }
  uint8_t *q = p->buf + SNN_STREAM_HEADER_LEN + SNN_STREAM_SAMPLE_LEN * p->count;
  q[0] = s->flags;
  for (int i = 0; i < 3; ++i) cfdeck_put_i16(q + 1 + 2 * i, s->setpoint[i]);
  for (int i = 0; i < 3; ++i) cfdeck_put_i16(q + 7 + 2 * i, s->measured[i]);
  p->count++;
  p->next_index = (uint16_t)(index + 1u);
  if (p->count < SNN_STREAM_SAMPLES_PER_PACKET) return 0;
  memcpy(out, p->buf, SNN_STREAM_PACKET_LEN);
  p->count = 0;
  return 1;
}

#endif /* SNN_STREAM_H */
