// The deck logic over a fake board: replies, modes, link supervision, statistics, the flight log, and the
// weight store on its files, including a power cut at every file operation of an upload.
#include <string.h>

#include "../app/deck_app.h"
#include "../app/ram_files.h"
#include "test_blob.h"  // the fixed test blob, generated into build/generated (Makefile)
#include "../core/blob.h"
#include "../core/crc32.h"
#include "check.h"

namespace {

class FakeHal final : public deck::Hal {
 public:
  uint32_t now_us = 1000;
  uint32_t now_ns = 0;
  deck::RamFiles<3, deck::kStoreFileMaxBytes> files;
  uint8_t uart_out[4096];
  uint32_t uart_len = 0;
  uint8_t usb_out[8192];
  uint32_t usb_len = 0;
  int reboots = 0;

  uint32_t micros() override { return now_us; }
  uint32_t nanos() override { return now_ns += 1500; }
  void uart_write(const uint8_t* d, uint32_t n) override {
    memcpy(uart_out + uart_len, d, n);
    uart_len += n;
  }
  void usb_write(const uint8_t* d, uint32_t n) override {
    if (usb_len + n <= sizeof(usb_out)) memcpy(usb_out + usb_len, d, n);
    usb_len += n;
  }
  bool file_create(const char* p) override { return files.create(p); }
  bool file_append(const uint8_t* d, uint32_t n) override { return files.append(d, n); }
  bool file_close() override { return files.close(); }
  int32_t file_size(const char* p) override { return files.size(p); }
  bool file_read(const char* p, uint32_t off, uint8_t* d, uint32_t n) override { return files.read(p, off, d, n); }
  bool file_rename(const char* a, const char* b) override { return files.rename(a, b); }
  bool file_remove(const char* p) override { return files.remove(p); }
  void watchdog_kick() override {}
  void reboot_to_bootloader() override { ++reboots; }
};

uint8_t g_log_storage[256 * deck::kLogRecordBytes];

struct Rig {
  FakeHal hal;
  deck::FlightLog log{g_log_storage, 256};
  deck::DeckApp app{hal, log, snn_test_blob, SNN_TEST_BLOB_SIZE};
  uint8_t seq = 0;
  Rig() { app.boot(); }

  cfdeck_reply_t exchange(bool armed, const int16_t sp[3], const int16_t m[3]) {
    cfdeck_request_t q = {seq++, static_cast<uint8_t>(armed ? CFDECK_FLAG_ARMED : 0), {}, {}};
    for (int i = 0; i < 3; ++i) q.setpoint[i] = sp[i], q.measured[i] = m[i];
    uint8_t f[CFDECK_REQUEST_LEN];
    cfdeck_encode_request(&q, f);
    hal.uart_len = 0;
    app.feed_uart(f, sizeof(f));
    cfdeck_reply_t r = {};
    CHECK_EQ(hal.uart_len, CFDECK_REPLY_LEN);
    cfdeck_parser_t p;
    cfdeck_parser_init(&p, CFDECK_TYPE_REPLY);
    uint8_t frame[CFDECK_MAX_FRAME_LEN];
    bool got = false;
    for (uint32_t i = 0; i < hal.uart_len; ++i) got |= cfdeck_parser_feed(&p, hal.uart_out[i], frame) != 0;
    CHECK(got);
    if (got) cfdeck_decode_reply(frame, &r);
    hal.now_us += 2000;
    return r;
  }

  // One USB request; returns the response payload length (status at resp[0]).
  uint32_t usb(uint8_t cmd, const uint8_t* payload, uint32_t len, uint8_t* resp) {
    static uint8_t frame[DECKUSB_MAX_FRAME];
    const uint32_t n = deckusb_encode(cmd, 7, payload, len, frame);
    hal.usb_len = 0;
    app.feed_usb(frame, n);
    deckusb_parser_t p;
    deckusb_parser_init(&p, 1);
    for (uint32_t i = 0; i < hal.usb_len; ++i) {
      const uint32_t got = deckusb_parser_feed(&p, hal.usb_out[i]);
      if (got) {
        CHECK_EQ(p.buf[3], cmd | DECKUSB_RESPONSE);
        const uint32_t plen = deckusb_get_u16(p.buf + 5);
        memcpy(resp, p.buf + DECKUSB_HEADER_LEN, plen);
        return plen;
      }
    }
    CHECK(!"no USB response");
    return 0;
  }

  // Uploads a blob in chunks and commits; returns the commit's status (resp[1] = blob status).
  uint8_t upload(const uint8_t* blob, uint32_t len, uint8_t* resp, uint32_t chunk = 500) {
    uint8_t req[16 + DECKUSB_MAX_DATA];
    deckusb_put_u32(req, len);
    deckusb_put_u32(req + 4, snn::crc32(blob, len));
    usb(DECKUSB_CMD_UPLOAD_BEGIN, req, 8, resp);
    if (resp[0] != DECKUSB_ST_OK) return resp[0];
    for (uint32_t off = 0; off < len; off += chunk) {
      const uint32_t n = len - off < chunk ? len - off : chunk;
      deckusb_put_u32(req, off);
      deckusb_put_u32(req + 4, snn::crc32(blob + off, n));
      memcpy(req + 8, blob + off, n);
      usb(DECKUSB_CMD_UPLOAD_CHUNK, req, 8 + n, resp);
      if (resp[0] != DECKUSB_ST_OK) return resp[0];
    }
    deckusb_put_u32(req, snn::crc32(blob, len));
    usb(DECKUSB_CMD_UPLOAD_COMMIT, req, 4, resp);
    return resp[0];
  }
};

const int16_t kSp[3] = {300, -200, 100};
const int16_t kM[3] = {-150, 80, 20};

uint8_t g_blob[snn::kBlobMaxSize];
// The default blob with another seed: distinguishable outputs.
const uint8_t* variant(uint32_t seed) {
  memcpy(g_blob, snn_test_blob, SNN_TEST_BLOB_SIZE);
  deckusb_put_u32(g_blob + 28, seed);
  deckusb_put_u32(g_blob + SNN_TEST_BLOB_SIZE - 4, snn::crc32(g_blob, SNN_TEST_BLOB_SIZE - 4));
  return g_blob;
}

// The replies' terms for n steps from a freshly loaded blob, computed with the core directly.
void reference_terms(const uint8_t* blob, uint32_t len, int n, int16_t (*out)[9]) {
  static snn::Weights w;
  static snn::Network net;
  CHECK_EQ(snn::blob_load(blob, len, &w, nullptr), snn::kBlobOk);
  snn::network_init(net, w);
  snn::StepInput in;
  for (int a = 0; a < 3; ++a) in.setpoint[a] = kSp[a] / 10.0f, in.measured[a] = kM[a] / 10.0f;
  snn::StepOutput o;
  for (int s = 0; s < n; ++s) {
    snn::network_step(net, in, o);
    for (int k = 0; k < 9; ++k) out[s][k] = cfdeck_sat_i16(o.terms[k / 3][k % 3]);
  }
}

}  // namespace

TEST(app_replies_match_core_and_echo_seq) {
  static Rig rig;
  int16_t want[50][9];
  reference_terms(snn_test_blob, SNN_TEST_BLOB_SIZE, 50, want);
  int mismatches = 0, nonzero = 0;
  for (int s = 0; s < 50; ++s) {
    const cfdeck_reply_t r = rig.exchange(true, kSp, kM);
    CHECK_EQ(r.seq, s);
    CHECK_EQ(r.status & ~CFDECK_STATUS_SATURATED, CFDECK_STATUS_RUNNING | CFDECK_STATUS_DEFAULT_WTS);
    for (int k = 0; k < 9; ++k) {
      mismatches += r.terms[k] != want[s][k];
      nonzero += r.terms[k] != 0;
    }
  }
  CHECK_EQ(mismatches, 0);
  CHECK(nonzero > 100);
  CHECK_EQ(rig.app.uart_parser().frames_ok, 50u);
  CHECK_EQ(rig.app.stats().steps, 50u);
}

TEST(app_disarmed_resets_and_steps_with_zero_input) {
  static Rig rig;
  for (int s = 0; s < 5; ++s) rig.exchange(true, kSp, kM);
  const cfdeck_reply_t r = rig.exchange(false, kSp, kM);
  CHECK(r.status & CFDECK_STATUS_RESET);
  CHECK(r.status & CFDECK_STATUS_RUNNING);
  rig.exchange(false, kSp, kM);
  CHECK_EQ(rig.app.stats().resets, 1u);  // one reset event, however long the Crazyflie stays disarmed
  CHECK_EQ(rig.app.network().rng.step, 7u);
  const cfdeck_reply_t armed = rig.exchange(true, kSp, kM);
  CHECK(!(armed.status & CFDECK_STATUS_RESET));
}

TEST(app_link_timeout_resets_and_reports) {
  static Rig rig;
  rig.app.config().link_timeout_us = 10000;
  for (int s = 0; s < 5; ++s) rig.exchange(true, kSp, kM);
  CHECK(rig.app.link_up());
  rig.hal.now_us += 5000;  // 7 ms since the last frame: late, not lost
  rig.exchange(true, kSp, kM);
  CHECK_EQ(rig.app.stats().frames_late, 1u);
  rig.hal.now_us += 20000;
  rig.app.poll();
  CHECK(!rig.app.link_up());
  CHECK_EQ(rig.app.stats().timeouts, 1u);
  CHECK(rig.app.network().axes[0].p.y == 0.0f);
  const cfdeck_reply_t r = rig.exchange(true, kSp, kM);
  CHECK(r.status & CFDECK_STATUS_RESET);
  CHECK(!(rig.exchange(true, kSp, kM).status & CFDECK_STATUS_RESET));
}

TEST(app_modes_bypass_and_standby) {
  static Rig rig;
  uint8_t resp[DECKUSB_MAX_PAYLOAD], mode = DECKUSB_MODE_BYPASS;
  rig.usb(DECKUSB_CMD_SET_MODE, &mode, 1, resp);
  CHECK_EQ(resp[0], DECKUSB_ST_OK);
  cfdeck_reply_t r = rig.exchange(true, kSp, kM);
  CHECK(r.status & CFDECK_STATUS_BYPASS);
  CHECK(r.status & CFDECK_STATUS_RUNNING);
  for (int k = 0; k < 9; ++k) CHECK_EQ(r.terms[k], 0);
  mode = DECKUSB_MODE_STANDBY;
  rig.usb(DECKUSB_CMD_SET_MODE, &mode, 1, resp);
  const uint32_t steps = rig.app.stats().steps;
  r = rig.exchange(true, kSp, kM);
  CHECK_EQ(r.status & (CFDECK_STATUS_BYPASS | CFDECK_STATUS_RUNNING), CFDECK_STATUS_BYPASS);
  CHECK_EQ(rig.app.stats().steps, steps);
  mode = 3;
  rig.usb(DECKUSB_CMD_SET_MODE, &mode, 1, resp);
  CHECK_EQ(resp[0], DECKUSB_ST_BAD_ARGUMENT);
}

TEST(app_usb_identify_stats_and_errors) {
  static Rig rig;
  uint8_t resp[DECKUSB_MAX_PAYLOAD];
  CHECK_EQ(rig.usb(DECKUSB_CMD_IDENTIFY, nullptr, 0, resp), 50u);
  CHECK_EQ(resp[0], DECKUSB_ST_OK);
  CHECK_EQ(resp[3], DECKUSB_VERSION);
  CHECK_EQ(deckusb_get_u16(resp + 5), SNN_UNITS_P);
  CHECK_EQ(deckusb_get_u16(resp + 9), SNN_UNITS_D);
  CHECK_EQ(resp[15], deck::kSlotDefault);
  CHECK_EQ(deckusb_get_u32(resp + 25), snn::crc32(snn_test_blob, SNN_TEST_BLOB_SIZE - 4));
  CHECK_EQ(resp[48], DECKUSB_WEIGHTS_NONE_STORED);
  CHECK_EQ(resp[49], 0);
  CHECK_EQ(rig.usb(0x55, nullptr, 0, resp), 1u);
  CHECK_EQ(resp[0], DECKUSB_ST_UNKNOWN_COMMAND);
  CHECK_EQ(rig.usb(DECKUSB_CMD_GET_STATS, resp, 3, resp), 1u);
  CHECK_EQ(resp[0], DECKUSB_ST_BAD_LENGTH);
  for (int s = 0; s < 3; ++s) rig.exchange(true, kSp, kM);
  const uint8_t junk[5] = {0xA5, 0x11, 0, 0, 0};
  rig.app.feed_uart(junk, 5);
  rig.app.feed_uart(junk, 5);  // two partial frames: neither counts as good
  CHECK_EQ(rig.usb(DECKUSB_CMD_GET_STATS, nullptr, 0, resp), 61u);
  CHECK_EQ(deckusb_get_u32(resp + 1), 3u);   // frames good
  CHECK_EQ(deckusb_get_u32(resp + 25), 3u);  // steps
  CHECK(deckusb_get_u32(resp + 33) > 0);     // loop min ns
  CHECK(deckusb_get_u32(resp + 41) >= deckusb_get_u32(resp + 33));
  rig.usb(DECKUSB_CMD_RESET_STATS, nullptr, 0, resp);
  rig.usb(DECKUSB_CMD_GET_STATS, nullptr, 0, resp);
  CHECK_EQ(deckusb_get_u32(resp + 1), 0u);
  rig.usb(DECKUSB_CMD_REBOOT_BOOTLOADER, nullptr, 0, resp);
  CHECK_EQ(rig.hal.reboots, 0);  // only after the response went out, in poll()
  rig.app.poll();
  CHECK_EQ(rig.hal.reboots, 1);
}

TEST(app_flight_log_records_and_decimation) {
  static Rig rig;
  uint8_t resp[DECKUSB_MAX_PAYLOAD], dec = 2;
  rig.usb(DECKUSB_CMD_LOG_START, &dec, 1, resp);
  CHECK_EQ(deckusb_get_u32(resp + 1), 256u);
  for (int s = 0; s < 10; ++s) rig.exchange(true, kSp, kM);
  rig.usb(DECKUSB_CMD_LOG_INFO, nullptr, 0, resp);
  CHECK_EQ(resp[1], 1);
  CHECK_EQ(deckusb_get_u32(resp + 13), 5u);  // next index: 5 records from 10 steps
  uint8_t req[6];
  deckusb_put_u32(req, 0);
  deckusb_put_u16(req + 4, 100);
  const uint32_t n = rig.usb(DECKUSB_CMD_LOG_READ, req, 6, resp);
  CHECK_EQ(deckusb_get_u16(resp + 5), 5);
  CHECK_EQ(n, 7u + 5u * deck::kLogRecordBytes);
  const uint8_t* rec = resp + 7;
  CHECK_EQ(rec[6], 0);                     // seq of step 0
  CHECK_EQ(rec[deck::kLogRecordBytes + 6], 2);  // decimation 2
  CHECK_EQ(cfdeck_get_i16(rec + 8), kSp[0]);
  CHECK_EQ(cfdeck_get_i16(rec + 18), kM[2]);
  for (int s = 0; s < 600; ++s) rig.exchange(true, kSp, kM);  // wraps the 256-record ring
  rig.usb(DECKUSB_CMD_LOG_INFO, nullptr, 0, resp);
  CHECK_EQ(deckusb_get_u32(resp + 13), 305u);
  CHECK_EQ(deckusb_get_u32(resp + 9), 305u - 256u);
}

TEST(app_upload_commit_and_boot_selection) {
  static Rig rig;
  uint8_t resp[DECKUSB_MAX_PAYLOAD];
  CHECK_EQ(rig.upload(variant(1111), SNN_TEST_BLOB_SIZE, resp), DECKUSB_ST_OK);
  CHECK_EQ(resp[2], deck::kSlotStored);
  CHECK_EQ(deckusb_get_u32(resp + 3), 1u);   // generation 1
  CHECK_EQ(rig.app.network().rng.seed, 1111u);
  CHECK_EQ(rig.upload(variant(2222), SNN_TEST_BLOB_SIZE, resp, 1008), DECKUSB_ST_OK);
  CHECK_EQ(resp[2], deck::kSlotStored);
  CHECK_EQ(deckusb_get_u32(resp + 3), 2u);
  CHECK_EQ(rig.hal.files.size(deck::kUploadPath), deck::kFileAbsent);  // renamed over the stored file
  CHECK_EQ(rig.hal.files.size(deck::kWeightsPath), static_cast<int32_t>(deck::kStoreHeaderBytes + SNN_TEST_BLOB_SIZE));
  // Read back the active blob and compare.
  uint8_t req[7] = {DECKUSB_SLOT_ACTIVE};
  deckusb_put_u32(req + 1, 30000);
  deckusb_put_u16(req + 5, 1000);
  rig.usb(DECKUSB_CMD_READ_BLOB, req, 7, resp);
  CHECK_EQ(resp[0], DECKUSB_ST_OK);
  CHECK_EQ(deckusb_get_u32(resp + 1), SNN_TEST_BLOB_SIZE);
  CHECK(memcmp(resp + 5, variant(2222) + 30000, 1000) == 0);
  req[0] = 1;  // there is no second slot any more
  rig.usb(DECKUSB_CMD_READ_BLOB, req, 7, resp);
  CHECK_EQ(resp[0], DECKUSB_ST_BAD_ARGUMENT);
  // Reboot: the stored weights run, and IDENTIFY says so.
  rig.app.boot();
  CHECK_EQ(rig.app.store().active_slot(), deck::kSlotStored);
  CHECK_EQ(rig.app.network().rng.seed, 2222u);
  CHECK_EQ(rig.usb(DECKUSB_CMD_IDENTIFY, nullptr, 0, resp), 50u);
  CHECK_EQ(resp[48], DECKUSB_WEIGHTS_UPLOADED);
  // A flipped blob bit: the built-in default runs, and the reason is the file's CRC.
  uint8_t* stored = rig.hal.files.bytes(deck::kWeightsPath);
  stored[deck::kStoreHeaderBytes + 500] ^= 0x01;
  rig.app.boot();
  CHECK_EQ(rig.app.store().active_slot(), deck::kSlotDefault);
  CHECK_EQ(rig.app.store().weights_source(), DECKUSB_WEIGHTS_STORED_BAD);
  CHECK_EQ(rig.app.store().weights_detail(), DECKUSB_STORED_BAD_HEADER);
  CHECK(rig.exchange(true, kSp, kM).status & CFDECK_STATUS_DEFAULT_WTS);
  stored[deck::kStoreHeaderBytes + 500] ^= 0x01;
  // A stored blob of another shape (its own CRCs right): the reason names the blob status.
  deckusb_put_u16(stored + deck::kStoreHeaderBytes + 22, 78);
  deckusb_put_u16(stored + deck::kStoreHeaderBytes + 24, 82);
  deckusb_put_u32(stored + deck::kStoreHeaderBytes + SNN_TEST_BLOB_SIZE - 4,
                  snn::crc32(stored + deck::kStoreHeaderBytes, SNN_TEST_BLOB_SIZE - 4));
  deckusb_put_u32(stored + 12, snn::crc32(stored + deck::kStoreHeaderBytes, SNN_TEST_BLOB_SIZE));
  deckusb_put_u32(stored + 16, snn::crc32(stored, 16));
  rig.app.boot();
  CHECK_EQ(rig.app.store().weights_source(), DECKUSB_WEIGHTS_STORED_BAD);
  CHECK_EQ(rig.app.store().weights_detail(), snn::kBlobWrongShape);
  // No file system (the mount failed): built-in, and that is the reason.
  rig.hal.files.down = true;
  rig.app.boot();
  CHECK_EQ(rig.app.store().weights_source(), DECKUSB_WEIGHTS_NO_FILE_SYSTEM);
  CHECK_EQ(rig.upload(variant(3333), SNN_TEST_BLOB_SIZE, resp), DECKUSB_ST_FLASH_ERROR);
  rig.hal.files.down = false;
  // Flashing the deck firmware wipes the program flash's file system: built-in, nothing stored.
  rig.hal.files.wipe();
  rig.app.boot();
  CHECK_EQ(rig.app.store().weights_source(), DECKUSB_WEIGHTS_NONE_STORED);
  CHECK_EQ(rig.app.store().active_slot(), deck::kSlotDefault);
}

TEST(app_upload_rejections_keep_running_weights) {
  static Rig rig;
  uint8_t resp[DECKUSB_MAX_PAYLOAD];
  CHECK_EQ(rig.upload(variant(1111), SNN_TEST_BLOB_SIZE, resp), DECKUSB_ST_OK);
  for (int s = 0; s < 10; ++s) rig.exchange(true, kSp, kM);
  rig.exchange(false, kSp, kM);  // landed: commits are allowed again
  // Wrong shape: rejected with its status; the network keeps running on the same weights and state.
  const uint8_t* b = variant(3333);
  memcpy(g_blob, b, SNN_TEST_BLOB_SIZE);
  deckusb_put_u16(g_blob + 22, 78);
  deckusb_put_u16(g_blob + 24, 82);
  deckusb_put_u32(g_blob + SNN_TEST_BLOB_SIZE - 4, snn::crc32(g_blob, SNN_TEST_BLOB_SIZE - 4));
  CHECK_EQ(rig.upload(g_blob, SNN_TEST_BLOB_SIZE, resp), DECKUSB_ST_BLOB_REJECTED);
  CHECK_EQ(resp[1], snn::kBlobWrongShape);
  CHECK_EQ(resp[2], deck::kSlotStored);  // the stored weights still run
  CHECK_EQ(rig.app.network().rng.seed, 1111u);
  CHECK_EQ(rig.app.network().rng.step, 11u);
  // Wrong version.
  variant(3333);
  deckusb_put_u16(g_blob + 4, 2);
  deckusb_put_u32(g_blob + SNN_TEST_BLOB_SIZE - 4, snn::crc32(g_blob, SNN_TEST_BLOB_SIZE - 4));
  CHECK_EQ(rig.upload(g_blob, SNN_TEST_BLOB_SIZE, resp), DECKUSB_ST_BLOB_REJECTED);
  CHECK_EQ(resp[1], snn::kBlobBadVersion);
  // The blob's own CRC field is wrong (the transfer CRC is right): rejected as "bad crc".
  variant(3333);
  g_blob[SNN_TEST_BLOB_SIZE - 1] ^= 0x40;
  CHECK_EQ(rig.upload(g_blob, SNN_TEST_BLOB_SIZE, resp), DECKUSB_ST_BLOB_REJECTED);
  CHECK_EQ(resp[1], snn::kBlobBadCrc);
  // Every chunk arrives, but the commit names another whole-blob CRC: refused, nothing switches.
  {
    uint8_t req[8 + 1008];
    const uint8_t* blob = variant(5555);
    const uint32_t crc = snn::crc32(blob, SNN_TEST_BLOB_SIZE);
    deckusb_put_u32(req, SNN_TEST_BLOB_SIZE);
    deckusb_put_u32(req + 4, crc);
    rig.usb(DECKUSB_CMD_UPLOAD_BEGIN, req, 8, resp);
    for (uint32_t off = 0; off < SNN_TEST_BLOB_SIZE; off += 1008) {
      const uint32_t n = SNN_TEST_BLOB_SIZE - off < 1008 ? SNN_TEST_BLOB_SIZE - off : 1008;
      deckusb_put_u32(req, off);
      deckusb_put_u32(req + 4, snn::crc32(blob + off, n));
      memcpy(req + 8, blob + off, n);
      rig.usb(DECKUSB_CMD_UPLOAD_CHUNK, req, 8 + n, resp);
      CHECK_EQ(resp[0], DECKUSB_ST_OK);
    }
    deckusb_put_u32(req, crc + 1);
    rig.usb(DECKUSB_CMD_UPLOAD_COMMIT, req, 4, resp);
    CHECK_EQ(resp[0], DECKUSB_ST_BAD_CRC);
    CHECK_EQ(rig.app.network().rng.seed, 1111u);
    CHECK_EQ(rig.app.store().active_slot(), deck::kSlotStored);
    CHECK_EQ(rig.hal.files.size(deck::kUploadPath), deck::kFileAbsent);  // the refused upload's file is gone
  }
  // A bad chunk CRC, a gap, a chunk without begin, an incomplete commit.
  uint8_t req[8 + 16];
  deckusb_put_u32(req, SNN_TEST_BLOB_SIZE);
  deckusb_put_u32(req + 4, 0);
  rig.usb(DECKUSB_CMD_UPLOAD_BEGIN, req, 8, resp);
  deckusb_put_u32(req, 0);
  deckusb_put_u32(req + 4, 12345);
  memcpy(req + 8, snn_test_blob, 16);
  rig.usb(DECKUSB_CMD_UPLOAD_CHUNK, req, 24, resp);
  CHECK_EQ(resp[0], DECKUSB_ST_BAD_CRC);
  deckusb_put_u32(req, 16);
  deckusb_put_u32(req + 4, snn::crc32(snn_test_blob, 16));
  rig.usb(DECKUSB_CMD_UPLOAD_CHUNK, req, 24, resp);
  CHECK_EQ(resp[0], DECKUSB_ST_BAD_OFFSET);
  deckusb_put_u32(req, 0);
  rig.usb(DECKUSB_CMD_UPLOAD_CHUNK, req, 24, resp);
  CHECK_EQ(resp[0], DECKUSB_ST_OK);
  rig.usb(DECKUSB_CMD_UPLOAD_CHUNK, req, 24, resp);  // the same chunk again (lost ack): fine
  CHECK_EQ(resp[0], DECKUSB_ST_OK);
  CHECK_EQ(deckusb_get_u32(resp + 1), 16u);
  rig.usb(DECKUSB_CMD_UPLOAD_COMMIT, req, 4, resp);
  CHECK_EQ(resp[0], DECKUSB_ST_BAD_STATE);  // incomplete
  rig.usb(DECKUSB_CMD_UPLOAD_ABORT, nullptr, 0, resp);
  rig.usb(DECKUSB_CMD_UPLOAD_CHUNK, req, 24, resp);
  CHECK_EQ(resp[0], DECKUSB_ST_BAD_STATE);
  CHECK_EQ(rig.app.store().active_slot(), deck::kSlotStored);
  CHECK_EQ(rig.hal.files.size(deck::kUploadPath), deck::kFileAbsent);  // abort removed it
  // Commit refused while the network flies an armed Crazyflie.
  rig.exchange(true, kSp, kM);
  CHECK_EQ(rig.upload(variant(4444), SNN_TEST_BLOB_SIZE, resp), DECKUSB_ST_BAD_STATE);
  rig.exchange(false, kSp, kM);
  CHECK_EQ(rig.upload(variant(4444), SNN_TEST_BLOB_SIZE, resp), DECKUSB_ST_OK);
}

TEST(app_power_cut_at_any_point_keeps_previous_weights) {
  // The stored file holds generation 1 (seed 1111). Then an upload of seed 2222 is cut before its k-th
  // mutating file call (create, append, close, rename, remove), for every k; after "power returns" the
  // deck runs seed 1111 until the rename has happened, and seed 2222 from then on: never the default.
  // (The file system's own atomicity under a cut inside one of those calls is tested on the real
  // littlefs: tests/deck/test_deck_littlefs.py.)
  static Rig rig;
  uint8_t resp[DECKUSB_MAX_PAYLOAD];
  CHECK_EQ(rig.upload(variant(1111), SNN_TEST_BLOB_SIZE, resp), DECKUSB_ST_OK);
  static deck::RamFiles<3, deck::kStoreFileMaxBytes> good;
  memcpy(&good, &rig.hal.files, sizeof(good));
  int old_ok = 0, new_ok = 0, wrong = 0;
  int64_t calls = -1;
  for (int64_t k = 0; calls < 0 || k <= calls; ++k) {
    memcpy(&rig.hal.files, &good, sizeof(good));
    rig.app.boot();
    rig.hal.files.mutations_left = k;
    const uint8_t st = rig.upload(variant(2222), SNN_TEST_BLOB_SIZE, resp, 1008);
    if (st == DECKUSB_ST_OK) calls = k;  // the first k with a complete upload: the sequence's length
    rig.hal.files.mutations_left = -1;
    rig.app.boot();  // power returns
    const uint32_t seed = rig.app.network().rng.seed;
    if (st != DECKUSB_ST_OK) {
      old_ok += seed == 1111u && rig.app.store().active_slot() == deck::kSlotStored;
      wrong += seed != 1111u;
    } else {
      new_ok += seed == 2222u && rig.app.store().active_slot() == deck::kSlotStored;
      wrong += seed != 2222u;
    }
  }
  CHECK_EQ(wrong, 0);
  CHECK(calls > 10);  // create, header, 29 chunks, close, rename (a cut before the rename keeps 1111)
  CHECK_EQ(old_ok, static_cast<int>(calls));
  CHECK_EQ(new_ok, 1);
}
