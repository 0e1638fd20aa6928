/*
 * Ground station <-> SNN deck USB-serial protocol, version 2: framing, CRC and the command set. The one
 * definition shared by the deck firmware and (through byte-comparing tests) neurocf_common/protocols/usb.py.
 * The document is docs/usb-protocol.md; a layout change bumps DECKUSB_VERSION.
 *
 * Header-only C99 (also valid C++), byte arrays only, no allocation, no globals.
 *
 * Frame = 0xD5 0x7E | version | command | seq | len (u16 LE) | payload[len] | crc32 (u32 LE)
 *   command  request: 0x01..0x7F; response: request command | 0x80
 *   seq      chosen by the host, echoed by the response
 *   len      0..DECKUSB_MAX_PAYLOAD
 *   crc32    zlib CRC-32 (IEEE, reflected 0xEDB88320, init/final xor 0xFFFFFFFF) of version..payload
 * A response payload starts with a status byte (DECKUSB_ST_*), then the command's data.
 */
#ifndef DECK_USB_H
#define DECK_USB_H

#include <stdint.h>
#include <string.h>

#define DECKUSB_SYNC0 0xD5u
#define DECKUSB_SYNC1 0x7Eu
#define DECKUSB_VERSION 2u
#define DECKUSB_HEADER_LEN 7u
#define DECKUSB_OVERHEAD 11u
#define DECKUSB_MAX_PAYLOAD 1024u
#define DECKUSB_MAX_FRAME (DECKUSB_OVERHEAD + DECKUSB_MAX_PAYLOAD)
#define DECKUSB_RESPONSE 0x80u
/* Largest data block in one chunk or read: payload minus the biggest fixed part (offset + crc + status). */
#define DECKUSB_MAX_DATA 1008u

/* Commands */
#define DECKUSB_CMD_IDENTIFY 0x01u
#define DECKUSB_CMD_UPLOAD_BEGIN 0x02u
#define DECKUSB_CMD_UPLOAD_CHUNK 0x03u
#define DECKUSB_CMD_UPLOAD_COMMIT 0x04u
#define DECKUSB_CMD_UPLOAD_ABORT 0x05u
#define DECKUSB_CMD_READ_BLOB 0x06u
#define DECKUSB_CMD_SET_MODE 0x07u
#define DECKUSB_CMD_GET_STATS 0x08u
#define DECKUSB_CMD_RESET_STATS 0x09u
#define DECKUSB_CMD_LOG_START 0x0Au
#define DECKUSB_CMD_LOG_STOP 0x0Bu
#define DECKUSB_CMD_LOG_INFO 0x0Cu
#define DECKUSB_CMD_LOG_READ 0x0Du
#define DECKUSB_CMD_REBOOT_BOOTLOADER 0x0Eu
#define DECKUSB_CMD_SET_CONFIG 0x0Fu

/* Response status */
#define DECKUSB_ST_OK 0u
#define DECKUSB_ST_UNKNOWN_COMMAND 1u
#define DECKUSB_ST_BAD_LENGTH 2u   /* payload length wrong for the command */
#define DECKUSB_ST_BAD_STATE 3u    /* e.g. a chunk without UPLOAD_BEGIN */
#define DECKUSB_ST_BAD_CRC 4u      /* chunk or whole-blob CRC mismatch */
#define DECKUSB_ST_BAD_OFFSET 5u   /* chunk not contiguous, or read beyond the blob */
#define DECKUSB_ST_BLOB_REJECTED 6u /* data[0] = the blob status (core/blob.h, docs/weights-format.md) */
#define DECKUSB_ST_FLASH_ERROR 7u
#define DECKUSB_ST_BAD_ARGUMENT 8u

/* Modes */
#define DECKUSB_MODE_RUN 0u     /* the network runs and its terms drive the Crazyflie */
#define DECKUSB_MODE_BYPASS 1u  /* the network runs (and logs) but replies say BYPASS with zero terms */
#define DECKUSB_MODE_STANDBY 2u /* the network is held in reset and does not step */

/* Slots named in READ_BLOB and IDENTIFY: the one stored (uploaded) blob, the running one, the built-in one */
#define DECKUSB_SLOT_STORED 0x00u
#define DECKUSB_SLOT_ACTIVE 0xFEu
#define DECKUSB_SLOT_DEFAULT 0xFFu

/* IDENTIFY's weights source: where the running weights come from, and why the built-in ones run */
#define DECKUSB_WEIGHTS_UPLOADED 0u       /* the stored weights, last uploaded */
#define DECKUSB_WEIGHTS_NONE_STORED 1u    /* built-in: nothing stored (never uploaded, or wiped by flashing) */
#define DECKUSB_WEIGHTS_STORED_BAD 2u     /* built-in: the stored file fails a check (the detail byte) */
#define DECKUSB_WEIGHTS_NO_FILE_SYSTEM 3u /* built-in: the deck's file system is not available */
/* Detail for DECKUSB_WEIGHTS_STORED_BAD: a blob status (core/blob.h), or this for the file's own header */
#define DECKUSB_STORED_BAD_HEADER 0xFFu

#define DECKUSB_LOG_RECORD_LEN 32u

static inline uint32_t deckusb_crc32_update(uint32_t crc, const uint8_t *data, uint32_t len) {
  static const uint32_t table[16] = {
      0x00000000u, 0x1DB71064u, 0x3B6E20C8u, 0x26D930ACu, 0x76DC4190u, 0x6B6B51F4u, 0x4DB26158u, 0x5005713Cu,
      0xEDB88320u, 0xF00F9344u, 0xD6D6A3E8u, 0xCB61B38Cu, 0x9B64C2B0u, 0x86D3D2D4u, 0xA00AE278u, 0xBDBDF21Cu};
  crc = ~crc;
  for (uint32_t i = 0; i < len; ++i) {
    crc ^= data[i];
    crc = (crc >> 4) ^ table[crc & 0x0Fu];
    crc = (crc >> 4) ^ table[crc & 0x0Fu];
  }
  return ~crc;
}

static inline void deckusb_put_u16(uint8_t *p, uint16_t v) {
  p[0] = (uint8_t)v;
  p[1] = (uint8_t)(v >> 8);
}
static inline void deckusb_put_u32(uint8_t *p, uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = (uint8_t)(v >> (8 * i));
}
static inline uint16_t deckusb_get_u16(const uint8_t *p) { return (uint16_t)(p[0] | (p[1] << 8)); }
static inline uint32_t deckusb_get_u32(const uint8_t *p) {
  return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

/* Builds a frame in out (at least DECKUSB_OVERHEAD + len bytes); returns its length, 0 if len too big. */
static inline uint32_t deckusb_encode(uint8_t command, uint8_t seq, const uint8_t *payload, uint32_t len,
                                      uint8_t *out) {
  if (len > DECKUSB_MAX_PAYLOAD) return 0;
  out[0] = DECKUSB_SYNC0;
  out[1] = DECKUSB_SYNC1;
  out[2] = DECKUSB_VERSION;
  out[3] = command;
  out[4] = seq;
  deckusb_put_u16(out + 5, (uint16_t)len);
  if (len) memmove(out + DECKUSB_HEADER_LEN, payload, len);
  deckusb_put_u32(out + DECKUSB_HEADER_LEN + len, deckusb_crc32_update(0, out + 2, 5u + len));
  return DECKUSB_OVERHEAD + len;
}

/*
 * Streaming parser, one byte at a time. want_response = 0 on the deck (accepts requests), 1 on the host.
 * After any rejection it rescans the buffered bytes for the next SYNC0, so a frame starting inside a
 * rejected one is still found. A corrupted length field can make it wait for bytes that never come: when
 * the line has been quiet for a while (the deck uses 20 ms), call deckusb_parser_idle(), which abandons
 * the partial frame at the front and rescans what follows it.
 * Every byte fed ends up in bytes_in_frames or bytes_dropped, or is still buffered (deckusb_parser_pending).
 * A delivered frame is at buf[0 .. returned length) until the next call.
 */
typedef struct {
  uint8_t buf[DECKUSB_MAX_FRAME];
  uint32_t len;
  uint32_t delivered; /* length of the frame at buf[0] handed out by the last call, 0 if none */
  uint8_t want_response;
  uint32_t frames_ok;
  uint32_t crc_errors;
  uint32_t header_errors; /* bad second sync byte, version, direction or length */
  uint32_t stalls;        /* partial frames abandoned by deckusb_parser_idle */
  uint32_t bytes_dropped;
  uint32_t bytes_in_frames;
} deckusb_parser_t;

static inline void deckusb_parser_init(deckusb_parser_t *p, uint8_t want_response) {
  memset(p, 0, sizeof(*p));
  p->want_response = want_response;
}

static inline uint32_t deckusb_parser_pending(const deckusb_parser_t *p) { return p->len - p->delivered; }

/* Drop the first buffered byte and everything up to the next SYNC0. */
static inline void deckusb_parser_skip(deckusb_parser_t *p) {
  uint32_t start = 1;
  while (start < p->len && p->buf[start] != DECKUSB_SYNC0) ++start;
  p->bytes_dropped += start;
  memmove(p->buf, p->buf + start, p->len - start);
  p->len -= start;
}

static inline void deckusb_parser_consume(deckusb_parser_t *p) {
  if (!p->delivered) return;
  memmove(p->buf, p->buf + p->delivered, p->len - p->delivered);
  p->len -= p->delivered;
  p->delivered = 0;
}

/* Checks the buffer front; returns the length of a valid frame there (delivered), else 0. */
static inline uint32_t deckusb_parser_scan(deckusb_parser_t *p) {
  for (;;) {
    if (p->len == 0) return 0;
    if (p->buf[0] != DECKUSB_SYNC0) {
      deckusb_parser_skip(p);
      continue;
    }
    if (p->len < 2) return 0;
    if (p->buf[1] != DECKUSB_SYNC1) goto reject_header;
    if (p->len < 3) return 0;
    if (p->buf[2] != DECKUSB_VERSION) goto reject_header;
    if (p->len < 4) return 0;
    if (((p->buf[3] & DECKUSB_RESPONSE) != 0) != (p->want_response != 0)) goto reject_header;
    if (p->len < DECKUSB_HEADER_LEN) return 0;
    {
      const uint32_t plen = deckusb_get_u16(p->buf + 5);
      if (plen > DECKUSB_MAX_PAYLOAD) goto reject_header;
      const uint32_t need = DECKUSB_OVERHEAD + plen;
      if (p->len < need) return 0;
      if (deckusb_crc32_update(0, p->buf + 2, 5u + plen) != deckusb_get_u32(p->buf + DECKUSB_HEADER_LEN + plen)) {
        p->crc_errors++;
        deckusb_parser_skip(p);
        continue;
      }
      p->frames_ok++;
      p->bytes_in_frames += need;
      p->delivered = need;
      return need;
    }
  reject_header:
    p->header_errors++;
    deckusb_parser_skip(p);
  }
}

/* Returns the frame length when `byte` completes a valid frame (then at p->buf until the next call). */
static inline uint32_t deckusb_parser_feed(deckusb_parser_t *p, uint8_t byte) {
  deckusb_parser_consume(p);
  if (p->len == 0 && byte != DECKUSB_SYNC0) {
    p->bytes_dropped++;
    return 0;
  }
  p->buf[p->len++] = byte;
  return deckusb_parser_scan(p);
}

/* The next complete frame already buffered (after a delivered one), without waiting for a byte. */
static inline uint32_t deckusb_parser_next(deckusb_parser_t *p) {
  deckusb_parser_consume(p);
  return deckusb_parser_scan(p);
}

/*
 * The line went quiet: unless a complete frame is at the front, abandon the partial frame there (one
 * skip to the next SYNC0) and rescan. Returns a frame length like deckusb_parser_feed; then collect any
 * further complete frames with deckusb_parser_next. Each call drops at least one byte of a partial frame.
 */
static inline uint32_t deckusb_parser_idle(deckusb_parser_t *p) {
  deckusb_parser_consume(p);
  const uint32_t frame = deckusb_parser_scan(p);
  if (frame || p->len == 0) return frame;
  p->stalls++;
  deckusb_parser_skip(p);
  return deckusb_parser_scan(p);
}

#endif /* DECK_USB_H */
