// store_trace: the weight store's exact sequence of file calls, recorded from the real WeightStore on
// the host (over RAM files), one JSON object per line on stdout, so that a test can replay it on the
// real littlefs with the Teensy's geometry (tests/deck/test_deck_littlefs.py).
//
//   store_trace BLOB [CHUNK]
//
// Scenario: boot on an empty file system; upload BLOB (generation 1); boot; upload BLOB with another
// seed (generation 2); boot. Chunks of CHUNK bytes (default 1008, the ground station's). Lines:
//   {"mark": "boot", "source": S}            after each boot (DECKUSB_WEIGHTS_*)
//   {"mark": "upload", "n": N}               before upload N's first call
//   {"mark": "committed", "n": N, "status": ST, "stored": "<hex of the stored file>"}
//   {"op": "create"|"append"|"close"|"size"|"read"|"rename"|"remove", ...}   one per Hal file call
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../app/ram_files.h"
#include "../app/weight_store.h"
#include "../core/crc32.h"
#include "../protocol/deck_usb.h"

namespace {

void hex(const uint8_t* d, uint32_t n) {
  for (uint32_t i = 0; i < n; ++i) printf("%02x", d[i]);
}

class TraceHal final : public deck::Hal {
 public:
  deck::RamFiles<3, deck::kStoreFileMaxBytes> files;
  uint32_t micros() override { return 0; }
  uint32_t nanos() override { return 0; }
  void uart_write(const uint8_t*, uint32_t) override {}
  void usb_write(const uint8_t*, uint32_t) override {}
  bool file_create(const char* p) override {
    printf("{\"op\": \"create\", \"path\": \"%s\"}\n", p);
    return files.create(p);
  }
  bool file_append(const uint8_t* d, uint32_t n) override {
    printf("{\"op\": \"append\", \"data\": \"");
    hex(d, n);
    printf("\"}\n");
    return files.append(d, n);
  }
  bool file_close() override {
    printf("{\"op\": \"close\"}\n");
    return files.close();
  }
  int32_t file_size(const char* p) override {
    const int32_t n = files.size(p);
    printf("{\"op\": \"size\", \"path\": \"%s\", \"result\": %d}\n", p, n);
    return n;
  }
  bool file_read(const char* p, uint32_t off, uint8_t* d, uint32_t n) override {
    const bool ok = files.read(p, off, d, n);
    printf("{\"op\": \"read\", \"path\": \"%s\", \"offset\": %u, \"len\": %u, \"ok\": %s, \"data\": \"", p, off, n,
           ok ? "true" : "false");
    if (ok) hex(d, n);
    printf("\"}\n");
    return ok;
  }
  bool file_rename(const char* a, const char* b) override {
    printf("{\"op\": \"rename\", \"from\": \"%s\", \"to\": \"%s\"}\n", a, b);
    return files.rename(a, b);
  }
  bool file_remove(const char* p) override {
    printf("{\"op\": \"remove\", \"path\": \"%s\"}\n", p);
    return files.remove(p);
  }
  void watchdog_kick() override {}
  void reboot_to_bootloader() override {}
};

uint8_t g_blob[snn::kBlobMaxSize];
uint8_t g_default[snn::kBlobMaxSize];
TraceHal g_hal;
snn::Weights g_weights;

void boot(deck::WeightStore& store) {
  store.boot(g_weights);
  printf("{\"mark\": \"boot\", \"source\": %u}\n", store.weights_source());
}

int upload(deck::WeightStore& store, int n, uint32_t len, uint32_t chunk) {
  printf("{\"mark\": \"upload\", \"n\": %d}\n", n);
  const uint32_t crc = snn::crc32(g_blob, len);
  uint8_t st = store.begin(len, crc);
  for (uint32_t off = 0; st == DECKUSB_ST_OK && off < len; off += chunk) {
    const uint32_t k = len - off < chunk ? len - off : chunk;
    st = store.chunk(off, snn::crc32(g_blob + off, k), g_blob + off, k);
  }
  uint8_t blob_status = 0;
  if (st == DECKUSB_ST_OK) st = store.commit(crc, g_weights, &blob_status);
  printf("{\"mark\": \"committed\", \"n\": %d, \"status\": %u, \"stored\": \"", n, st);
  const int32_t size = g_hal.files.size(deck::kWeightsPath);
  if (size > 0) hex(g_hal.files.bytes(deck::kWeightsPath), static_cast<uint32_t>(size));
  printf("\"}\n");
  return st == DECKUSB_ST_OK ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || argc > 3) {
    fprintf(stderr, "usage: store_trace BLOB [CHUNK]\n");
    return 2;
  }
  FILE* f = fopen(argv[1], "rb");
  if (!f) {
    fprintf(stderr, "store_trace: cannot open %s\n", argv[1]);
    return 2;
  }
  const uint32_t len = static_cast<uint32_t>(fread(g_blob, 1, sizeof(g_blob), f));
  fclose(f);
  const uint32_t chunk = argc == 3 ? static_cast<uint32_t>(strtoul(argv[2], nullptr, 10)) : DECKUSB_MAX_DATA;
  if (len < snn::kBlobMinSize || chunk == 0 || chunk > DECKUSB_MAX_DATA) {
    fprintf(stderr, "store_trace: %s is no blob, or the chunk size is not 1..%u\n", argv[1], DECKUSB_MAX_DATA);
    return 2;
  }
  memcpy(g_default, g_blob, len);
  static deck::WeightStore store(g_hal, g_default, len);
  boot(store);
  int failed = upload(store, 1, len, chunk);
  boot(store);
  deckusb_put_u32(g_blob + 28, deckusb_get_u32(g_blob + 28) + 1);  // another seed: another blob
  deckusb_put_u32(g_blob + len - 4, snn::crc32(g_blob, len - 4));
  failed |= upload(store, 2, len, chunk);
  boot(store);
  return failed;
}
