// Every rejection rule of docs/weights-format.md, on mutations of the compiled-in test blob (CRC fixed up
// after each mutation so the intended check is the one that fires), and "rejected -> target untouched".
#include <math.h>
#include <string.h>

#include "test_blob.h"  // the fixed test blob, generated into build/generated (Makefile)
#include "../core/blob.h"
#include "../core/crc32.h"
#include "check.h"

namespace {

uint8_t g_buf[2 * snn::kBlobMaxSize];
snn::Weights g_target;

void put_u16(uint8_t* p, uint16_t v) {
  p[0] = static_cast<uint8_t>(v);
  p[1] = static_cast<uint8_t>(v >> 8);
}
void put_u32(uint8_t* p, uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<uint8_t>(v >> (8 * i));
}
void put_f32(uint8_t* p, float f) {
  uint32_t b;
  memcpy(&b, &f, 4);
  put_u32(p, b);
}
void fix_crc(uint8_t* b, uint32_t len) { put_u32(b + len - 4, snn::crc32(b, len - 4)); }

uint32_t fresh() {
  memcpy(g_buf, snn_test_blob, SNN_TEST_BLOB_SIZE);
  return SNN_TEST_BLOB_SIZE;
}

// Offset of array `which` (0 = enc_offset ... 8 = w_out) of pathway `k` in parameter set 0.
uint32_t array_offset(int k, int which) {
  uint32_t off = 64;
  for (int i = 0; i < k; ++i) off += 24 + 36 * snn::kUnits[i];
  return off + 24 + 4 * snn::kUnits[k] * which;
}

snn::BlobStatus status_after(void (*mutate)(uint8_t*), bool crc = true) {
  const uint32_t len = fresh();
  mutate(g_buf);
  if (crc) fix_crc(g_buf, len);
  return snn::blob_validate(g_buf, len, nullptr);
}

}  // namespace

TEST(blob_default_is_valid) {
  snn::BlobInfo info;
  CHECK_EQ(snn::blob_validate(snn_test_blob, SNN_TEST_BLOB_SIZE, &info), snn::kBlobOk);
  CHECK_EQ(info.total_size, 34844u);
  CHECK_EQ(info.n_param_sets, 3);
  CHECK_EQ(info.axis_mask, 7);
}

TEST(blob_rejections) {
  const uint32_t len = fresh();
  CHECK_EQ(snn::blob_validate(g_buf, 67, nullptr), snn::kBlobTooShort);
  CHECK_EQ(snn::blob_validate(g_buf, len - 1, nullptr), snn::kBlobSizeMismatch);
  CHECK_EQ(status_after([](uint8_t* b) { b[0] = 'X'; }), snn::kBlobBadMagic);
  CHECK_EQ(status_after([](uint8_t* b) { put_u16(b + 4, 2); }), snn::kBlobBadVersion);
  CHECK_EQ(status_after([](uint8_t* b) { put_u16(b + 6, 63); }), snn::kBlobBadHeaderSize);
  CHECK_EQ(status_after([](uint8_t* b) { put_u32(b + 8, 34845); }), snn::kBlobSizeMismatch);
  CHECK_EQ(status_after([](uint8_t* b) { b[100] ^= 0x10; }, false), snn::kBlobBadCrc);
  CHECK_EQ(status_after([](uint8_t* b) { put_u16(b + 22, 82); }), snn::kBlobLayoutMismatch);
  CHECK_EQ(status_after([](uint8_t* b) { b[12] = 3; }), snn::kBlobBadRngKind);
  CHECK_EQ(status_after([](uint8_t* b) { b[12] = 2; }), snn::kBlobOk);  // ctrhash32s
  CHECK_EQ(status_after([](uint8_t* b) { b[13] = 0; }), snn::kBlobBadAxisMask);
  CHECK_EQ(status_after([](uint8_t* b) { b[13] = 8; }), snn::kBlobBadAxisMask);
  CHECK_EQ(status_after([](uint8_t* b) { b[17] = 3; }), snn::kBlobBadAxisParamSet);
  CHECK_EQ(status_after([](uint8_t* b) { b[21] = 2; }), snn::kBlobBadInputKind);
  CHECK_EQ(status_after([](uint8_t* b) { put_u16(b + 22, 79), put_u16(b + 24, 81); }), snn::kBlobBadUnits);
  CHECK_EQ(status_after([](uint8_t* b) { put_u16(b + 22, 0), put_u16(b + 24, 160); }), snn::kBlobBadUnits);
  CHECK_EQ(status_after([](uint8_t* b) { b[15] = 8; }), snn::kBlobBadIwtaMask);
  CHECK_EQ(status_after([](uint8_t* b) { b[34] = 1; }), snn::kBlobReservedNonZero);
  CHECK_EQ(status_after([](uint8_t* b) { b[63] = 1; }), snn::kBlobReservedNonZero);
  CHECK_EQ(status_after([](uint8_t* b) { b[64 + 20] = 1; }), snn::kBlobReservedNonZero);
  CHECK_EQ(status_after([](uint8_t* b) { put_f32(b + array_offset(1, 2) + 8, NAN); }), snn::kBlobNotFinite);
  CHECK_EQ(status_after([](uint8_t* b) { put_f32(b + 64 + 12, INFINITY); }), snn::kBlobNotFinite);
  CHECK_EQ(status_after([](uint8_t* b) { put_u32(b + 64 + 4, 0); put_u32(b + 68, 0x7FF00000u); }), snn::kBlobNotFinite);
  CHECK_EQ(status_after([](uint8_t* b) { put_f32(b + array_offset(0, 3), 1.5f); }), snn::kBlobBadDecay);
  CHECK_EQ(status_after([](uint8_t* b) { put_f32(b + array_offset(2, 4) + 4, -0.1f); }), snn::kBlobBadDecay);
  CHECK_EQ(status_after([](uint8_t* b) { put_f32(b + array_offset(1, 7), -1.0f); }), snn::kBlobBadCounterBound);
  CHECK_EQ(status_after([](uint8_t* b) { put_u16(b + 22, 78), put_u16(b + 24, 82); }), snn::kBlobWrongShape);
}

TEST(blob_param_set_count_and_layout) {
  // Four sets that add up: only the set count is wrong.
  const uint32_t len = fresh();
  const uint32_t set_bytes = (len - 68) / 3;
  memcpy(g_buf + len - 4, g_buf + 64, set_bytes);
  const uint32_t len4 = len + set_bytes;
  g_buf[14] = 4;
  put_u32(g_buf + 8, len4);
  fix_crc(g_buf, len4);
  CHECK_EQ(snn::blob_validate(g_buf, len4, nullptr), snn::kBlobBadParamSetCount);
  // One set used by all three axes, truncated accordingly: valid.
  const uint32_t len1 = 64 + set_bytes + 4;
  fresh();
  g_buf[14] = 1;
  g_buf[16] = g_buf[17] = g_buf[18] = 0;
  put_u32(g_buf + 8, len1);
  fix_crc(g_buf, len1);
  CHECK_EQ(snn::blob_validate(g_buf, len1, nullptr), snn::kBlobOk);
  g_buf[18] = 1;  // yaw names a set that does not exist
  fix_crc(g_buf, len1);
  CHECK_EQ(snn::blob_validate(g_buf, len1, nullptr), snn::kBlobBadAxisParamSet);
  g_buf[13] = 0b011;  // ... but yaw is inactive: fine
  fix_crc(g_buf, len1);
  CHECK_EQ(snn::blob_validate(g_buf, len1, nullptr), snn::kBlobOk);
}

TEST(blob_rejected_leaves_target_untouched) {
  memset(&g_target, 0x5A, sizeof(g_target));
  const uint32_t len = fresh();
  put_u16(g_buf + 22, 78);
  put_u16(g_buf + 24, 82);
  fix_crc(g_buf, len);
  static snn::Weights before;
  memcpy(&before, &g_target, sizeof(before));
  CHECK_EQ(snn::blob_load(g_buf, len, &g_target, nullptr), snn::kBlobWrongShape);
  CHECK(memcmp(&before, &g_target, sizeof(before)) == 0);
  fresh();
  CHECK_EQ(snn::blob_load(g_buf, len, &g_target, nullptr), snn::kBlobOk);
  CHECK(memcmp(&before, &g_target, sizeof(before)) != 0);
  CHECK(g_target.sets[1].i.one_minus_tau == 1.0f - g_target.sets[1].i.tau);
}

TEST(crc32_matches_zlib) {
  const uint8_t text[] = "123456789";
  CHECK_EQ(snn::crc32(text, 9), 0xCBF43926u);
  CHECK_EQ(snn::crc32_update(snn::crc32(text, 4), text + 4, 5), 0xCBF43926u);
}
