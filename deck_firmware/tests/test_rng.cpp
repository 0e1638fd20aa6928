// Generator test vectors: MT19937 from GOLDEN.md §4 (the authors' effective seed), ctrhash32 and ctrhash32s from the
// Python reference (training/snn/rng.py), computed independently.
#include <string.h>

#include "../core/rng.h"
#include "check.h"

TEST(mt19937_golden_vectors) {
  snn::Mt19937 mt;
  snn::mt_seed(mt, 3833600303u);
  uint32_t raw[641];
  for (uint32_t& r : raw) r = snn::mt_next(mt);
  CHECK_EQ(raw[0], 1935990273u);
  CHECK_EQ(raw[1], 3313514541u);
  CHECK_EQ(raw[2], 3319377399u);
  CHECK_EQ(raw[3], 3723175100u);
  CHECK_EQ(raw[4], 1054353496u);
  CHECK_EQ(raw[639], 1460422858u);
  CHECK_EQ(raw[640], 12240214u);
}

TEST(mt19937_uniform_rounds_once_and_can_be_one) {
  snn::Rng rng;
  snn::rng_init(rng, snn::kRngMt19937, 3833600303u);
  float u[641];
  snn::rng_fill_step(rng, u, 641);
  CHECK(u[0] == 0.450757861f);
  CHECK(u[640] == 0.0028498969f);
  // 2^32 - 1 rounds up to exactly 1.0 in f32 (GOLDEN.md §4).
  CHECK(static_cast<float>(4294967295.0 * (1.0 / 4294967296.0)) == 1.0f);
}

TEST(ctrhash32_vectors) {
  snn::Rng rng;
  snn::rng_init(rng, snn::kRngCtrHash32, 1);
  float u[4];
  snn::rng_fill_step(rng, u, 4);
  const uint32_t want0[4] = {1492470133u, 2988215890u, 2105998277u, 1507683795u};
  for (int k = 0; k < 4; ++k) CHECK(u[k] == static_cast<float>(want0[k] >> 8) * (1.0f / 16777216.0f));
  CHECK_EQ(rng.step, 1u);
  const uint32_t base = snn::ctrhash_mix(123456u ^ 0xDEADBEEFu);
  CHECK_EQ(snn::ctrhash_mix(base), 455210541u);
  CHECK_EQ(snn::ctrhash_mix(base + snn::kCtrHashGamma), 2931187942u);
  CHECK_EQ(snn::ctrhash_mix(base + 2 * snn::kCtrHashGamma), 1110076276u);
  // The step counter wraps after 2^32 steps.
  rng.step = 0xFFFFFFFFu;
  snn::rng_fill_step(rng, u, 2);
  CHECK(u[0] == static_cast<float>(1859829568u >> 8) * (1.0f / 16777216.0f));
  CHECK(u[1] == static_cast<float>(3250858268u >> 8) * (1.0f / 16777216.0f));
  CHECK_EQ(rng.step, 0u);
}

// ctrhash32s (stratified) vectors from training/snn/rng.py: seed 1, three default axes (pathways of 80, 80,
// 160 units), steps 0 and 12345; f32 bit patterns of units 0, 1, 2, 79, 80, 81, 241, 400, 959.
static uint32_t float_bits(float f) {
  uint32_t u;
  memcpy(&u, &f, sizeof u);
  return u;
}

TEST(ctrhash32s_vectors_match_the_reference) {
  snn::Rng rng;
  snn::rng_init(rng, snn::kRngCtrHash32S, 1u);
  const int units[9] = {80, 80, 160, 80, 80, 160, 80, 80, 160};
  const int probe[9] = {0, 1, 2, 79, 80, 81, 241, 400, 959};
  const uint32_t want0[9] = {1051847314u, 1051847314u, 1064774851u, 1055314344u, 1060248718u,
                             1060248718u, 1046005760u, 1045181500u, 1057997740u};
  const uint32_t want1[9] = {1056317412u, 1056317412u, 1036663648u, 1058374525u, 1022954944u,
                             1022954944u, 1064436620u, 1051380170u, 1036596240u};
  float u[960];
  snn::rng_fill_step_stratified(rng, u, units, 9);
  for (int i = 0; i < 9; ++i) CHECK_EQ(float_bits(u[probe[i]]), want0[i]);
  CHECK_EQ(rng.step, 1u);
  rng.step = 12345u;
  snn::rng_fill_step_stratified(rng, u, units, 9);
  for (int i = 0; i < 9; ++i) CHECK_EQ(float_bits(u[probe[i]]), want1[i]);
  // the Weyl offsets c_1, c_2, c_79
  CHECK_EQ(float_bits(rng.strata[1]), 1058944890u);
  CHECK_EQ(float_bits(rng.strata[2]), 1047641038u);
  CHECK_EQ(float_bits(rng.strata[79]), 1062411920u);
}
