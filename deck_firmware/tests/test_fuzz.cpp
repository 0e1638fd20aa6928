// Fuzzing of the four frame parsers (UART request and reply, USB request and response) with mutated
// frames. Errors detectable by construction (<= 3 flipped bits, bursts up to the CRC width, truncations,
// a wrong version or type, a wrong length field) must never be accepted; for random multi-byte
// corruption of the CRC-covered bytes, and for an inserted or deleted byte (a shift, which a CRC sees as
// a random error), the false-accept rate is measured and printed next to its theoretical value 2^-16
// (UART) / 2^-32 (USB). Every trial also checks that the parser's
// counters account for every byte fed and that a valid frame right after the garbage is found.
// Deterministic (fixed seed): the counts are reproducible.
#include <stdio.h>
#include <string.h>

#include "../protocol/cf_deck_uart.h"
#include "../protocol/deck_usb.h"
#include "check.h"

namespace {

struct Prng {
  uint64_t s;
  uint32_t next() {
    s += 0x9E3779B97F4A7C15ull;
    uint64_t z = s;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return static_cast<uint32_t>((z ^ (z >> 31)) >> 16);
  }
  uint32_t below(uint32_t n) { return next() % n; }
};

enum Mutation { kBitFlips, kBurst, kTruncate, kInsertDelete, kHeader, kRandomBytes, kMutations };
const char* const kMutationNames[kMutations] = {"1-3 bit flips", "burst", "truncation", "insert/delete byte",
                                                "wrong version/type/length", "random multi-byte"};

struct Tally {
  uint64_t trials[kMutations] = {};
  uint64_t false_accepts[kMutations] = {};
  uint64_t missed_followers = 0;
  uint64_t splice_trials = 0;         // garbage followed by a valid frame
  uint64_t splice_false_accepts = 0;  // ... where garbage + the frame's head passed as a frame
  uint64_t accounting_errors = 0;
};

// A protocol under test: makes valid frames, fixes CRCs, feeds a fresh parser.
struct UartSide {
  uint8_t type;
  uint32_t make(Prng& r, uint8_t* out) const {
    if (type == CFDECK_TYPE_REQUEST) {
      cfdeck_request_t q;
      q.seq = static_cast<uint8_t>(r.next());
      q.flags = static_cast<uint8_t>(r.next() & 1);
      for (int i = 0; i < 3; ++i) q.setpoint[i] = static_cast<int16_t>(r.next()), q.measured[i] = static_cast<int16_t>(r.next());
      cfdeck_encode_request(&q, out);
      return CFDECK_REQUEST_LEN;
    }
    cfdeck_reply_t p;
    p.seq = static_cast<uint8_t>(r.next());
    p.status = static_cast<uint8_t>(r.next());
    for (int i = 0; i < 9; ++i) p.terms[i] = static_cast<int16_t>(r.next());
    cfdeck_encode_reply(&p, out);
    return CFDECK_REPLY_LEN;
  }
  uint32_t crc_bits() const { return 16; }
  uint32_t covered_from() const { return 2; }  // seq onwards (hdr is checked separately)
  void refinish(uint8_t* f, uint32_t len) const { cfdeck_finish(f, len); }
  void wrong_header(Prng& r, uint8_t* f, uint32_t len) const {
    uint8_t h;
    do h = static_cast<uint8_t>(r.next()); while (h == f[1]);
    f[1] = h;
    refinish(f, len);
  }
  // Feeds bytes; returns the number of frames accepted that differ from `original`, and whether the
  // original (or follower) was seen. Checks the byte accounting.
  template <typename Fn>
  void feed(const uint8_t* bytes, uint32_t n, Fn&& on_frame, uint64_t& accounting_errors) const {
    static cfdeck_parser_t p;
    cfdeck_parser_init(&p, type);
    uint8_t frame[CFDECK_MAX_FRAME_LEN];
    for (uint32_t i = 0; i < n; ++i) {
      if (cfdeck_parser_feed(&p, bytes[i], frame)) on_frame(frame, cfdeck_frame_len(type));
    }
    if (p.bytes_in_frames + p.bytes_dropped + p.len != n) ++accounting_errors;
  }
};

struct UsbSide {
  uint8_t response;
  uint32_t make(Prng& r, uint8_t* out) const {
    uint8_t payload[64];
    const uint32_t len = r.below(sizeof(payload) + 1);
    for (uint32_t i = 0; i < len; ++i) payload[i] = static_cast<uint8_t>(r.next());
    const uint8_t cmd = static_cast<uint8_t>((r.next() & 0x7F) | (response ? DECKUSB_RESPONSE : 0));
    return deckusb_encode(cmd, static_cast<uint8_t>(r.next()), payload, len, out);
  }
  uint32_t crc_bits() const { return 32; }
  uint32_t covered_from() const { return 4; }  // seq onwards
  void refinish(uint8_t* f, uint32_t len) const {
    const uint32_t plen = len - DECKUSB_OVERHEAD;
    deckusb_put_u32(f + DECKUSB_HEADER_LEN + plen, deckusb_crc32_update(0, f + 2, 5 + plen));
  }
  void wrong_header(Prng& r, uint8_t* f, uint32_t len) const {
    switch (r.below(4)) {
      case 0:  // second sync byte
        f[1] ^= static_cast<uint8_t>(1 + r.below(255));
        break;
      case 1:  // version
        f[2] = static_cast<uint8_t>(DECKUSB_VERSION + 1 + r.below(250));
        break;
      case 2:  // direction
        f[3] ^= DECKUSB_RESPONSE;
        break;
      default: {  // length field that disagrees with the bytes sent (the sender's CRC covers its own bytes)
        const uint16_t plen = deckusb_get_u16(f + 5);
        uint16_t wrong;
        do wrong = static_cast<uint16_t>(r.below(DECKUSB_MAX_PAYLOAD + 200)); while (wrong == plen);
        refinish(f, len);
        deckusb_put_u16(f + 5, wrong);
        return;
      }
    }
    refinish(f, len);
  }
  template <typename Fn>
  void feed(const uint8_t* bytes, uint32_t n, Fn&& on_frame, uint64_t& accounting_errors) const {
    static deckusb_parser_t p;
    deckusb_parser_init(&p, response);
    for (uint32_t i = 0; i < n; ++i) {
      const uint32_t got = deckusb_parser_feed(&p, bytes[i]);
      if (got) on_frame(p.buf, got);
    }
    // The line goes quiet: drain what a corrupted length field left waiting.
    while (deckusb_parser_pending(&p)) {
      for (uint32_t got = deckusb_parser_idle(&p); got; got = deckusb_parser_next(&p)) on_frame(p.buf, got);
    }
    if (p.bytes_in_frames + p.bytes_dropped + deckusb_parser_pending(&p) != n) ++accounting_errors;
  }
};

template <typename Side>
Tally fuzz(const Side& side, uint64_t trials, uint64_t seed) {
  Tally t;
  Prng r{seed};
  static uint8_t orig[DECKUSB_MAX_FRAME], mut[2 * DECKUSB_MAX_FRAME + 64], follower[DECKUSB_MAX_FRAME];
  for (uint64_t n = 0; n < trials; ++n) {
    const uint32_t len = side.make(r, orig);
    uint32_t mlen = len;
    memcpy(mut, orig, len);
    const Mutation kind = static_cast<Mutation>(n % kMutations);
    switch (kind) {
      case kBitFlips: {
        const uint32_t flips = 1 + r.below(3);
        uint32_t pos[3];
        for (uint32_t i = 0; i < flips; ++i) {
          bool dup;
          do {
            pos[i] = r.below(len * 8);
            dup = false;
            for (uint32_t k = 0; k < i; ++k) dup |= pos[k] == pos[i];
          } while (dup);
          mut[pos[i] / 8] ^= static_cast<uint8_t>(1u << (pos[i] % 8));
        }
        break;
      }
      case kBurst: {
        const uint32_t blen = 2 + r.below(side.crc_bits() - 1);  // 2..crc_bits bits
        const uint32_t start = r.below(len * 8 - blen + 1);
        for (uint32_t b = 0; b < blen; ++b) {
          const bool edge = b == 0 || b == blen - 1;
          if (edge || (r.next() & 1)) mut[(start + b) / 8] ^= static_cast<uint8_t>(1u << ((start + b) % 8));
        }
        break;
      }
      case kTruncate:
        mlen = 1 + r.below(len - 1);
        break;
      case kInsertDelete: {
        const uint32_t at = 1 + r.below(len - 1);
        if (r.next() & 1) {
          memmove(mut + at + 1, mut + at, len - at);
          mut[at] = static_cast<uint8_t>(r.next());
          mlen = len + 1;
        } else {
          memmove(mut + at, mut + at + 1, len - at - 1);
          mlen = len - 1;
        }
        break;
      }
      case kHeader:
        side.wrong_header(r, mut, len);
        break;
      default: {
        const uint32_t span = len - side.covered_from();
        const uint32_t k = 2 + r.below(span - 1);
        for (uint32_t i = 0; i < k; ++i) mut[side.covered_from() + r.below(span)] = static_cast<uint8_t>(r.next());
        if (memcmp(mut, orig, len) == 0) mut[len - 1] ^= 1;
        break;
      }
    }
    ++t.trials[kind];
    // Pass 1: the mutated frame alone. Any accepted frame other than the original is a false accept.
    bool false_accept = false;
    side.feed(mut, mlen, [&](const uint8_t* f, uint32_t flen) {
      if (flen != len || memcmp(f, orig, len) != 0) false_accept = true;
    }, t.accounting_errors);
    if (false_accept) ++t.false_accepts[kind];
    // Pass 2 (every 8th trial without a false accept, for speed): a valid frame right after the garbage
    // is still found.
    if (n % 8 == 0 && !false_accept) {
      const uint32_t flen = side.make(r, follower);
      memcpy(mut + mlen, follower, flen);
      bool seen = false, spliced = false;
      side.feed(mut, mlen + flen, [&](const uint8_t* f, uint32_t l) {
        // The original itself may reappear (a truncated frame completed by the follower's first byte).
        if ((l == flen && memcmp(f, follower, flen) == 0) || (l == len && memcmp(f, orig, len) == 0)) {
          seen = true;
        } else {
          spliced = true;
        }
      }, t.accounting_errors);
      ++t.splice_trials;
      if (spliced) ++t.splice_false_accepts;
      if (!seen && !spliced) ++t.missed_followers;
    }
  }
  return t;
}

void report_and_check(const char* name, const Tally& t, uint32_t crc_bits) {
  uint64_t total = 0;
  for (int k = 0; k < kMutations; ++k) total += t.trials[k];
  printf("fuzz %s: %llu mutated frames\n", name, static_cast<unsigned long long>(total));
  for (int k = 0; k < kMutations; ++k) {
    printf("  %-26s %8llu trials, %5llu false accepts", kMutationNames[k], static_cast<unsigned long long>(t.trials[k]),
           static_cast<unsigned long long>(t.false_accepts[k]));
    if (k == kRandomBytes || k == kInsertDelete) {
      const double theory = 1.0 / static_cast<double>(1ull << crc_bits);
      printf("  (rate %.3g, theory 2^-%u = %.3g)", static_cast<double>(t.false_accepts[k]) / t.trials[k], crc_bits,
             theory);
    } else {
      CHECK_EQ(t.false_accepts[k], 0u);
    }
    printf("\n");
  }
  // A splice (the head of the next frame completing a damaged one) is a random error to the CRC.
  printf("  %-26s %8llu trials, %5llu false accepts  (rate %.3g, theory 2^-%u = %.3g)\n", "garbage + valid frame",
         static_cast<unsigned long long>(t.splice_trials), static_cast<unsigned long long>(t.splice_false_accepts),
         static_cast<double>(t.splice_false_accepts) / t.splice_trials, crc_bits, 1.0 / static_cast<double>(1ull << crc_bits));
  CHECK_EQ(t.accounting_errors, 0u);
  CHECK_EQ(t.missed_followers, 0u);
}

}  // namespace

TEST(fuzz_uart_parsers) {
  report_and_check("uart request (deck side)", fuzz(UartSide{CFDECK_TYPE_REQUEST}, 1200000, 1), 16);
  report_and_check("uart reply (crazyflie side)", fuzz(UartSide{CFDECK_TYPE_REPLY}, 1200000, 2), 16);
}

TEST(fuzz_usb_parsers) {
  report_and_check("usb request (deck side)", fuzz(UsbSide{0}, 300000, 3), 32);
  report_and_check("usb response (host side)", fuzz(UsbSide{1}, 300000, 4), 32);
}

TEST(uart_random_garbage_then_frames) {
  // 1 MB of random bytes interleaved with valid frames: every valid frame after a full frame's worth of
  // clean bytes is recovered; counters add up.
  Prng r{9};
  static cfdeck_parser_t p;
  cfdeck_parser_init(&p, CFDECK_TYPE_REQUEST);
  uint8_t frame[CFDECK_MAX_FRAME_LEN], out[CFDECK_MAX_FRAME_LEN];
  uint64_t fed = 0, sent = 0, got = 0;
  for (int block = 0; block < 20000; ++block) {
    const uint32_t garbage = r.below(64);
    for (uint32_t i = 0; i < garbage; ++i, ++fed) cfdeck_parser_feed(&p, static_cast<uint8_t>(r.next()), out);
    cfdeck_request_t q = {static_cast<uint8_t>(block), 1, {1, 2, 3}, {4, 5, 6}};
    cfdeck_encode_request(&q, frame);
    ++sent;
    for (uint32_t i = 0; i < CFDECK_REQUEST_LEN; ++i, ++fed) {
      if (cfdeck_parser_feed(&p, frame[i], out) && memcmp(out, frame, CFDECK_REQUEST_LEN) == 0) ++got;
    }
  }
  CHECK(got == sent);
  CHECK(p.bytes_in_frames + p.bytes_dropped + p.len == fed);
}
