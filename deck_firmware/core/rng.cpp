#include "rng.h"

#include <math.h>

namespace snn {

void mt_seed(Mt19937& mt, uint32_t seed) {
  mt.key[0] = seed;
  for (int i = 1; i < Mt19937::kN; ++i) {
    uint32_t prev = mt.key[i - 1];
    mt.key[i] = 1812433253u * (prev ^ (prev >> 30)) + static_cast<uint32_t>(i);
  }
  mt.pos = Mt19937::kN;
}

// The 2002 reference twist: each word mixes its upper bit with the next word's lower 31 bits.
static void mt_twist(Mt19937& mt) {
  constexpr int kM = 397;
  constexpr uint32_t kMatrixA = 0x9908b0dfu, kUpper = 0x80000000u, kLower = 0x7fffffffu;
  uint32_t* k = mt.key;
  auto mix = [](uint32_t hi, uint32_t lo, uint32_t far) {
    uint32_t y = (hi & kUpper) | (lo & kLower);
    return far ^ (y >> 1) ^ ((y & 1u) ? kMatrixA : 0u);
  };
  int i = 0;
  for (; i < Mt19937::kN - kM; ++i) k[i] = mix(k[i], k[i + 1], k[i + kM]);
  for (; i < Mt19937::kN - 1; ++i) k[i] = mix(k[i], k[i + 1], k[i + kM - Mt19937::kN]);
  k[Mt19937::kN - 1] = mix(k[Mt19937::kN - 1], k[0], k[kM - 1]);
  mt.pos = 0;
}

uint32_t mt_next(Mt19937& mt) {
  if (mt.pos >= Mt19937::kN) mt_twist(mt);
  uint32_t y = mt.key[mt.pos++];
  y ^= y >> 11;
  y ^= (y << 7) & 0x9d2c5680u;
  y ^= (y << 15) & 0xefc60000u;
  y ^= y >> 18;
  return y;
}

void rng_init(Rng& rng, uint8_t kind, uint32_t seed) {
  rng.kind = kind;
  rng.seed = seed;
  rng.step = 0;
  mt_seed(rng.mt, seed);
  const double phi = 0.6180339887498949;  // (sqrt(5) - 1) / 2 rounded to f64, 0x3FE3C6EF372FE950
  for (int p = 0; p < kMaxStrata; ++p) {
    const double product = static_cast<double>(p) * phi;
    rng.strata[p] = static_cast<float>(product - floor(product));
  }
}

void rng_fill_step_stratified(Rng& rng, float* out, const int* units, int n_pathways) {
  const uint32_t base = ctrhash_mix(rng.step ^ rng.seed);
  uint32_t offset = 0;
  for (int k = 0; k < n_pathways; ++k) {
    const float u = static_cast<float>(ctrhash_mix(base + offset) >> 8) * (1.0f / 16777216.0f);
    offset += kCtrHashGamma;
    for (int p = 0; p < units[k] / 2; ++p) {
      const float shifted = stratified_uniform(u, rng.strata[p]);
      out[2 * p] = shifted;
      out[2 * p + 1] = shifted;
    }
    out += units[k];
  }
  rng.step += 1u;
}

void rng_fill_step(Rng& rng, float* out, int n) {
  if (rng.kind == kRngMt19937) {
    for (int k = 0; k < n; ++k) {
      out[k] = static_cast<float>(static_cast<double>(mt_next(rng.mt)) * (1.0 / 4294967296.0));
    }
  } else {
    const uint32_t base = ctrhash_mix(rng.step ^ rng.seed);
    uint32_t offset = 0;
    for (int k = 0; k < n; ++k) {
      out[k] = static_cast<float>(ctrhash_mix(base + offset) >> 8) * (1.0f / 16777216.0f);
      offset += kCtrHashGamma;
    }
  }
  rng.step += 1u;
}

}  // namespace snn
