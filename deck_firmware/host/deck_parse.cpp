// deck_parse: feeds stdin, byte by byte, to one of the four C frame parsers and prints every accepted
// frame (hex, one per line) and then the parser's counters as one JSON line. The Python mirrors are
// compared with it byte for byte (tests/deck/test_deck_protocols.py).
//
//   deck_parse uart-request|uart-reply|usb-request|usb-response [--idle-at N]... < bytes
// --idle-at N calls deckusb_parser_idle (then _next) after N bytes have been fed (USB only; repeatable,
// ascending), as a quiet line would.
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../protocol/cf_deck_uart.h"
#include "../protocol/deck_usb.h"

namespace {

void print_hex(const uint8_t* p, uint32_t n) {
  for (uint32_t i = 0; i < n; ++i) printf("%02x", p[i]);
  putchar('\n');
}

uint8_t g_in[1 << 24];
deckusb_parser_t g_usb;

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    fprintf(stderr, "usage: deck_parse uart-request|uart-reply|usb-request|usb-response [--idle-at N]... < bytes\n");
    return 2;
  }
  const char* mode = argv[1];
  long idle_at[256];
  int n_idle = 0;
  for (int i = 2; i + 1 < argc && n_idle < 256; i += 2) {
    if (strcmp(argv[i], "--idle-at") != 0) return 2;
    idle_at[n_idle++] = strtol(argv[i + 1], nullptr, 10);
  }
  const size_t n = fread(g_in, 1, sizeof(g_in), stdin);
  if (!strncmp(mode, "uart-", 5)) {
    cfdeck_parser_t p;
    cfdeck_parser_init(&p, !strcmp(mode, "uart-request") ? CFDECK_TYPE_REQUEST : CFDECK_TYPE_REPLY);
    uint8_t frame[CFDECK_MAX_FRAME_LEN];
    for (size_t i = 0; i < n; ++i) {
      if (cfdeck_parser_feed(&p, g_in[i], frame)) print_hex(frame, cfdeck_frame_len(p.want_type));
    }
    printf("{\"frames_ok\": %u, \"crc_errors\": %u, \"header_errors\": %u, \"bytes_dropped\": %u, "
           "\"bytes_in_frames\": %u, \"pending\": %u}\n",
           p.frames_ok, p.crc_errors, p.header_errors, p.bytes_dropped, p.bytes_in_frames, p.len);
    return 0;
  }
  if (strncmp(mode, "usb-", 4) != 0) return 2;
  deckusb_parser_init(&g_usb, !strcmp(mode, "usb-response"));
  int next_idle = 0;
  for (size_t i = 0; i <= n; ++i) {
    while (next_idle < n_idle && idle_at[next_idle] == static_cast<long>(i)) {
      for (uint32_t got = deckusb_parser_idle(&g_usb); got; got = deckusb_parser_next(&g_usb)) print_hex(g_usb.buf, got);
      ++next_idle;
    }
    if (i == n) break;
    const uint32_t got = deckusb_parser_feed(&g_usb, g_in[i]);
    if (got) print_hex(g_usb.buf, got);
  }
  printf("{\"frames_ok\": %u, \"crc_errors\": %u, \"header_errors\": %u, \"stalls\": %u, \"bytes_dropped\": %u, "
         "\"bytes_in_frames\": %u, \"pending\": %u}\n",
         g_usb.frames_ok, g_usb.crc_errors, g_usb.header_errors, g_usb.stalls, g_usb.bytes_dropped,
         g_usb.bytes_in_frames, deckusb_parser_pending(&g_usb));
  return 0;
}
