// The encoder's two uniform generators (docs/network.md, "Random numbers").
//
// mt19937 (kind 0): one MT19937 stream, init_genrand(seed):
//   mt[0] = seed; mt[i] = 1812433253 * (mt[i-1] ^ (mt[i-1] >> 30)) + i   (mod 2^32)
//   twist every 624 outputs, temper each word; U = f32(u * 2^-32) in f64, one rounding (U may be 1.0).
// ctrhash32 (kind 1): counter-based, every draw a pure function of (seed, step s, draw k):
//   h(x): x ^= x >> 16; x *= 0x7feb352d; x ^= x >> 15; x *= 0x846ca68b; x ^= x >> 16
//   base_s = h(s ^ seed); u = h(base_s + k * 0x9E3779B9); U = f32((u >> 8) * 2^-24), exact, in [0, 1).
// ctrhash32s (kind 2): one ctrhash32 draw u_k per pathway (k = the pathway's place in the draw order),
//   spread over its pairs: c_p = f32(frac(f64(p) * phi)), phi = (sqrt(5) - 1) / 2;
//   U = f32(u_k + c_p), if U >= 1 then U = f32(U - 1); units 2p and 2p+1 both get U.
#ifndef SNN_RNG_H
#define SNN_RNG_H

#include <stdint.h>

namespace snn {

enum RngKind : uint8_t { kRngMt19937 = 0, kRngCtrHash32 = 1, kRngCtrHash32S = 2 };

constexpr int kMaxStrata = 128;  // pairs per pathway the stratified generator can spread over

struct Mt19937 {
  static constexpr int kN = 624;
  uint32_t key[kN];
  int pos;  // next word of key to temper; kN means "twist first"
};

void mt_seed(Mt19937& mt, uint32_t seed);
uint32_t mt_next(Mt19937& mt);

inline uint32_t ctrhash_mix(uint32_t x) {
  x ^= x >> 16;
  x *= 0x7feb352du;
  x ^= x >> 15;
  x *= 0x846ca68bu;
  x ^= x >> 16;
  return x;
}

constexpr uint32_t kCtrHashGamma = 0x9E3779B9u;

// ctrhash32s: the pair's uniform from the pathway's u_k and the pair's Weyl offset c_p (both in [0, 1)):
// f32(u + c), minus 1 (exact) when it reaches 1.
inline float stratified_uniform(float u, float c) {
  float shifted = u + c;
  if (shifted >= 1.0f) shifted = shifted - 1.0f;
  return shifted;
}
static_assert(kMaxStrata >= 1, "the stratified generator needs a table");

// The generator of one network: kind, seed, and the state of whichever kind runs.
struct Rng {
  uint8_t kind;
  uint32_t seed;
  uint32_t step;  // ctrhash32: the u32 step counter (counts steps for mt19937 too, for statistics)
  Mt19937 mt;
  float strata[kMaxStrata];  // ctrhash32s: the Weyl offsets c_p
};

void rng_init(Rng& rng, uint8_t kind, uint32_t seed);
// Writes the n uniforms of the current step to out[0..n-1] and advances to the next step.
void rng_fill_step(Rng& rng, float* out, int n);
// ctrhash32s: writes the uniforms of n_pathways pathways of units[k] units each (in draw order, every
// units[k] even and <= 2 * kMaxStrata) to out and advances to the next step.
void rng_fill_step_stratified(Rng& rng, float* out, const int* units, int n_pathways);

}  // namespace snn

#endif
