// The control step of network.h (equations there). Portable C++ loops, plus, on the Cortex-M7, inner loops
// in inline assembly for the flight configurations (ctrhash32 or ctrhash32s draws, no spike recording;
// plain and IWTA pathways) that perform the same f32 operations in the same order (checked against the
// host build under QEMU by the parity tests; -DSNN_PORTABLE_LOOPS builds the C++ loops there too).
#include "network.h"

#include <string.h>

namespace snn {

namespace {

// theta = theta0 + k * 0 = theta0 follows from t = 0.
template <int N>
void pathway_reset(PathwayState<N>& s) {
  memset(&s, 0, sizeof(s));
}

// (u >> 8) * 2^-24 exactly. On the M7 one fixed-point conversion (24 fraction bits) does both the
// int -> float conversion and the scaling; it is exact because u >> 8 fits the f32 significand.
inline float unit_from_u24(uint32_t u24) {
#if defined(__ARM_ARCH_7EM__) && defined(__ARM_FP) && defined(__thumb2__)
  float f;
  __asm("vmov %0, %1\n\tvcvt.f32.u32 %0, %0, #24" : "=t"(f) : "r"(u24));
  return f;
#else
  return static_cast<float>(u24) * (1.0f / 16777216.0f);
#endif
}

// The IWTA counter clamp "if t < -B: t = -B; then if t > B: t = B". Where the FPU has IEEE maxNum/minNum
// (the M7's VMAXNM/VMINNM) they compute it in one instruction each; t and B are never NaN (finite
// parameters, finite arithmetic), and the two forms can differ only in the sign of a zero t, which no
// output depends on (theta0 + k * (+-0) == theta0).
inline float clamp_counter(float t, float bound) {
#if defined(__ARM_ARCH_7EM__) && defined(__ARM_FP) && (__ARM_FP & 8) && defined(__thumb2__)
  // ARMv7E-M with a double-precision FPU is FPv5 (Cortex-M7), which has VMAXNM/VMINNM.
  float lo;
  __asm("vneg.f32 %0, %1" : "=t"(lo) : "t"(bound));
  __asm("vmaxnm.f32 %0, %0, %1\n\tvminnm.f32 %0, %0, %2" : "+t"(t) : "t"(lo), "t"(bound));
  return t;
#else
  t = t < -bound ? -bound : t;
  return t > bound ? bound : t;
#endif
}

// Uniform sources for the pathway loops, consumed one pair (units 2p, 2p+1) at a time: begin_pathway()
// before a pathway's first pair, then pair(p, U0, U1) for p = 0..N/2-1 in order. The draws are generated
// inside the loop (ctrhash32, ctrhash32s) or read from the step's pre-filled buffer (mt19937, a
// sequential stream); all give exactly the values of rng.h.
struct CtrHashDraws {
  uint32_t base;
  uint32_t offset;  // k * gamma for the next draw k
  float next() {
    const float u = unit_from_u24(ctrhash_mix(base + offset) >> 8);
    offset += kCtrHashGamma;
    return u;
  }
  void begin_pathway() {}
  void pair(int, float& u0, float& u1) {
    u0 = next();
    u1 = next();
  }
};

// ctrhash32s: one ctrhash32 word per pathway, u_k; pair p gets U = f32(u_k + c_p), minus 1 if U >= 1
// (exact), for both of its units.
static_assert(kUnits[0] / 2 <= kMaxStrata && kUnits[1] / 2 <= kMaxStrata && kUnits[2] / 2 <= kMaxStrata,
              "a pathway has more pairs than Rng::strata holds");
struct StratifiedDraws {
  uint32_t base;
  uint32_t offset;      // k * gamma for the next pathway k
  const float* strata;  // c_0, c_1, ... (Rng::strata)
  float u;              // u_k of the current pathway
  void begin_pathway() {
    u = unit_from_u24(ctrhash_mix(base + offset) >> 8);
    offset += kCtrHashGamma;
  }
  void pair(int p, float& u0, float& u1) { u0 = u1 = stratified_uniform(u, strata[p]); }
};

struct BufferDraws {
  const float* p;
  void begin_pathway() {}
  void pair(int, float& u0, float& u1) {
    u0 = p[0];
    u1 = p[1];
    p += 2;
  }
};

#if defined(__ARM_ARCH_7EM__) && defined(__ARM_FP) && (__ARM_FP & 8) && defined(__thumb2__) && \
    !defined(SNN_PORTABLE_LOOPS)
#define SNN_M7_ASM 1
// The plain pathway's loop for the Cortex-M7 (FPv5) with ctrhash32 draws, without spike recording (a
// flight configuration). Exactly the operations of pathway_step_plain below, in the same order and
// rounding (every VFP arithmetic instruction is one IEEE f32 operation, round to nearest even), with one
// load-multiple for a unit's 9 parameters and one load/store-multiple for its (c, v).
//   draw: u = h(base + k * gamma); U = (u >> 8) * 2^-24 (fixed-point conversion, exact)
//   tuned = b * x + a;  I = tuned > U ? w : 0;  c = c * di + I;  v = v * dv + c;
//   if v >= theta0: v -= theta0, acc += wo, spikes++
inline float plain_loop_m7(const UnitParams* up, const UnitParams* end, NeuronState* np, float x, uint32_t base,
                           uint32_t& offset, int& count) {
  float acc;  // early-clobber output: never shares a register with `zero`
  const float zero = 0.0f;
  uint32_t off = offset;
  uint32_t spikes;
  uint32_t tmp;
  __asm volatile(
      "vmov.f32 %[acc], %[zero]\n\t"
      "movs   %[spikes], #0\n\t"
      "1:\n\t"
      "add    %[tmp], %[base], %[off]\n\t"
      "add    %[off], %[off], %[gamma]\n\t"
      "eor    %[tmp], %[tmp], %[tmp], lsr #16\n\t"
      "mul    %[tmp], %[tmp], %[m1]\n\t"
      "eor    %[tmp], %[tmp], %[tmp], lsr #15\n\t"
      "mul    %[tmp], %[tmp], %[m2]\n\t"
      "eor    %[tmp], %[tmp], %[tmp], lsr #16\n\t"
      "lsr    %[tmp], %[tmp], #8\n\t"
      "vmov   s3, %[tmp]\n\t"
      "vcvt.f32.u32 s3, s3, #24\n\t"
      "vldmia %[up]!, {s4-s12}\n\t"
      "vldmia %[np], {s13-s14}\n\t"
      "vmul.f32 s15, s4, %[x]\n\t"
      "vadd.f32 s15, s15, s5\n\t"
      "vcmpe.f32 s15, s3\n\t"
      "vmrs   APSR_nzcv, fpscr\n\t"
      "vselgt.f32 s15, s6, %[zero]\n\t"
      "vmul.f32 s13, s13, s7\n\t"
      "vadd.f32 s13, s13, s15\n\t"
      "vmul.f32 s14, s14, s8\n\t"
      "vadd.f32 s14, s14, s13\n\t"
      "vcmpe.f32 s14, s9\n\t"
      "vmrs   APSR_nzcv, fpscr\n\t"
      "blt    2f\n\t"
      "vsub.f32 s14, s14, s9\n\t"
      "vadd.f32 %[acc], %[acc], s10\n\t"
      "add    %[spikes], %[spikes], #1\n\t"
      "2:\n\t"
      "vstmia %[np]!, {s13-s14}\n\t"
      "cmp    %[up], %[end]\n\t"
      "bne    1b\n\t"
      : [up] "+r"(up), [np] "+r"(np), [off] "+r"(off), [acc] "=&t"(acc), [spikes] "=&r"(spikes),
        [tmp] "=&r"(tmp)
      : [end] "r"(end), [base] "r"(base), [gamma] "r"(kCtrHashGamma), [m1] "r"(0x7feb352du),
        [m2] "r"(0x846ca68bu), [x] "t"(x), [zero] "t"(zero)
      : "s3", "s4", "s5", "s6", "s7", "s8", "s9", "s10", "s11", "s12", "s13", "s14", "s15", "cc", "memory");
  offset = off;
  count = static_cast<int>(spikes);
  return acc;
}

// Everything of an IWTA pair after its encoder, shared by both IWTA loops (the generators differ only in
// how e0 (s6) and e1 (s7) are drawn): drive, both counters, thresholds, CUBA-LIF and readout, then the
// stores and the loop branch. Register contract: s6/s7 = e0/e1, s10-s16 and s19-s25 = the pair's
// parameters as loaded by the callers' vldmia.
#define SNN_M7_IWTA_PAIR_AFTER_ENCODER \
  "vadd.f32 s26, s6, s7\n\t"            \
  "vldmia %[tp], {s4-s5}\n\t"           \
  "vldmia %[np], {s27-s30}\n\t"         \
  /* neuron 2k */                          \
  "vsub.f32 s4, s4, s6\n\t"             \
  "vadd.f32 s4, s4, s7\n\t"             \
  "vneg.f32 s9, s16\n\t"                \
  "vmaxnm.f32 s4, s4, s9\n\t"           \
  "vminnm.f32 s4, s4, s16\n\t"          \
  "vmul.f32 s9, s15, s4\n\t"            \
  "vadd.f32 s9, s13, s9\n\t"            \
  "vmul.f32 s8, s10, s26\n\t"           \
  "vmul.f32 s27, s27, s11\n\t"          \
  "vadd.f32 s27, s27, s8\n\t"           \
  "vmul.f32 s28, s28, s12\n\t"          \
  "vadd.f32 s28, s28, s27\n\t"          \
  "vcmpe.f32 s28, s9\n\t"               \
  "vmrs   APSR_nzcv, fpscr\n\t"         \
  "blt    2f\n\t"                       \
  "vsub.f32 s28, s28, s9\n\t"           \
  "vadd.f32 %[acc], %[acc], s14\n\t"    \
  "add    %[spikes], %[spikes], #1\n\t" \
  "2:\n\t"                              \
  /* neuron 2k+1 */                        \
  "vsub.f32 s5, s5, s7\n\t"             \
  "vadd.f32 s5, s5, s6\n\t"             \
  "vneg.f32 s18, s25\n\t"               \
  "vmaxnm.f32 s5, s5, s18\n\t"          \
  "vminnm.f32 s5, s5, s25\n\t"          \
  "vmul.f32 s18, s24, s5\n\t"           \
  "vadd.f32 s18, s22, s18\n\t"          \
  "vmul.f32 s17, s19, s26\n\t"          \
  "vmul.f32 s29, s29, s20\n\t"          \
  "vadd.f32 s29, s29, s17\n\t"          \
  "vmul.f32 s30, s30, s21\n\t"          \
  "vadd.f32 s30, s30, s29\n\t"          \
  "vcmpe.f32 s30, s18\n\t"              \
  "vmrs   APSR_nzcv, fpscr\n\t"         \
  "blt    3f\n\t"                       \
  "vsub.f32 s30, s30, s18\n\t"          \
  "vadd.f32 %[acc], %[acc], s23\n\t"    \
  "add    %[spikes], %[spikes], #1\n\t" \
  "3:\n\t"                              \
  "vstmia %[tp]!, {s4-s5}\n\t"          \
  "vstmia %[np]!, {s27-s30}\n\t"        \
  "cmp    %[up], %[end]\n\t"            \
  "bne    1b\n\t"

// The IWTA pathway's loop, same conditions, one pair (2k, 2k+1) per iteration, exactly the operations of
// pathway_step_iwta below:
//   e0 = tuned0 > U0, e1 = tuned1 > U1 (1.0 / 0.0);  drive = e0 + e1
//   neuron 2k (ej = e0, eq = e1), then 2k+1 (ej = e1, eq = e0):
//     I = w * drive;  t = clamp(t - ej + eq, -B, B) (VMAXNM/VMINNM);  theta = theta0 + k * t
//     c = c * di + I;  v = v * dv + c;  if v >= theta: v -= theta, acc += wo, spikes++
inline float iwta_loop_m7(const UnitParams* up, const UnitParams* end, NeuronState* np, float* tp, float x,
                          uint32_t base, uint32_t& offset, int& count) {
  float acc;
  const float zero = 0.0f, one = 1.0f;
  uint32_t off = offset;
  uint32_t spikes;
  uint32_t tmp;
  __asm volatile(
      "vmov.f32 %[acc], %[zero]\n\t"
      "movs   %[spikes], #0\n\t"
      "1:\n\t"
      // two draws: U0 -> s4, U1 -> s5
      "add    %[tmp], %[base], %[off]\n\t"
      "add    %[off], %[off], %[gamma]\n\t"
      "eor    %[tmp], %[tmp], %[tmp], lsr #16\n\t"
      "mul    %[tmp], %[tmp], %[m1]\n\t"
      "eor    %[tmp], %[tmp], %[tmp], lsr #15\n\t"
      "mul    %[tmp], %[tmp], %[m2]\n\t"
      "eor    %[tmp], %[tmp], %[tmp], lsr #16\n\t"
      "lsr    %[tmp], %[tmp], #8\n\t"
      "vmov   s4, %[tmp]\n\t"
      "vcvt.f32.u32 s4, s4, #24\n\t"
      "add    %[tmp], %[base], %[off]\n\t"
      "add    %[off], %[off], %[gamma]\n\t"
      "eor    %[tmp], %[tmp], %[tmp], lsr #16\n\t"
      "mul    %[tmp], %[tmp], %[m1]\n\t"
      "eor    %[tmp], %[tmp], %[tmp], lsr #15\n\t"
      "mul    %[tmp], %[tmp], %[m2]\n\t"
      "eor    %[tmp], %[tmp], %[tmp], lsr #16\n\t"
      "lsr    %[tmp], %[tmp], #8\n\t"
      "vmov   s5, %[tmp]\n\t"
      "vcvt.f32.u32 s5, s5, #24\n\t"
      // unit 2k: b a w di dv th0 wo k B -> s8..s16; unit 2k+1 -> s17..s25
      "vldmia %[up]!, {s8-s16}\n\t"
      "vldmia %[up]!, {s17-s25}\n\t"
      "vmul.f32 s8, s8, %[x]\n\t"
      "vadd.f32 s8, s8, s9\n\t"
      "vcmpe.f32 s8, s4\n\t"
      "vmrs   APSR_nzcv, fpscr\n\t"
      "vselgt.f32 s6, %[one], %[zero]\n\t"
      "vmul.f32 s17, s17, %[x]\n\t"
      "vadd.f32 s17, s17, s18\n\t"
      "vcmpe.f32 s17, s5\n\t"
      "vmrs   APSR_nzcv, fpscr\n\t"
      "vselgt.f32 s7, %[one], %[zero]\n\t"
      SNN_M7_IWTA_PAIR_AFTER_ENCODER
      : [up] "+r"(up), [np] "+r"(np), [tp] "+r"(tp), [off] "+r"(off), [acc] "=&t"(acc), [spikes] "=&r"(spikes),
        [tmp] "=&r"(tmp)
      : [end] "r"(end), [base] "r"(base), [gamma] "r"(kCtrHashGamma), [m1] "r"(0x7feb352du),
        [m2] "r"(0x846ca68bu), [x] "t"(x), [zero] "t"(zero), [one] "t"(one)
      : "s4", "s5", "s6", "s7", "s8", "s9", "s10", "s11", "s12", "s13", "s14", "s15", "s16", "s17", "s18", "s19",
        "s20", "s21", "s22", "s23", "s24", "s25", "s26", "s27", "s28", "s29", "s30", "s31", "cc", "memory");
  offset = off;
  count = static_cast<int>(spikes);
  return acc;
}

// The stratified shared uniform of a pair (ctrhash32s) into register U, with T as scratch, from the
// pathway's u_k and the next Weyl offset c_p (*strata++):  U = u + c;  U = U >= 1 ? f32(U - 1) : U.
#define SNN_M7_STRAT_PAIR_U(U, T)        \
  "vldmia %[cp]!, {" T "}\n\t"          \
  "vadd.f32 " U ", %[u], " T "\n\t"     \
  "vsub.f32 " T ", " U ", %[one]\n\t"   \
  "vcmpe.f32 " U ", %[one]\n\t"         \
  "vmrs   APSR_nzcv, fpscr\n\t"         \
  "vselge.f32 " U ", " T ", " U "\n\t"

// The plain pathway's loop with ctrhash32s draws (the default model's flight configuration), one pair per
// iteration: the pair's U once, then units 2p and 2p+1 exactly as in plain_loop_m7 (same operations, same
// order, the readout sum still sequential over j), with one load-multiple for both units' (c, v).
//   U = stratified(u_k, c_p)
//   unit j = 2p, 2p+1: tuned = b * x + a;  I = tuned > U ? w : 0;  c = c * di + I;  v = v * dv + c;
//                      if v >= theta0: v -= theta0, acc += wo, spikes++
inline float plain_loop_strat_m7(const UnitParams* up, const UnitParams* end, NeuronState* np, float x, float u,
                                 const float* strata, int& count) {
  float acc;
  const float zero = 0.0f, one = 1.0f;
  uint32_t spikes;
  __asm volatile(
      "vmov.f32 %[acc], %[zero]\n\t"
      "movs   %[spikes], #0\n\t"
      "1:\n\t"
      SNN_M7_STRAT_PAIR_U("s3", "s2")
      // unit 2p: b a w di dv th0 wo k B -> s4..s12; unit 2p+1 -> s16..s24; (c, v) of both -> s25..s28
      "vldmia %[up]!, {s4-s12}\n\t"
      "vldmia %[up]!, {s16-s24}\n\t"
      "vldmia %[np], {s25-s28}\n\t"
      "vmul.f32 s13, s4, %[x]\n\t"
      "vadd.f32 s13, s13, s5\n\t"
      "vcmpe.f32 s13, s3\n\t"
      "vmrs   APSR_nzcv, fpscr\n\t"
      "vselgt.f32 s13, s6, %[zero]\n\t"
      "vmul.f32 s25, s25, s7\n\t"
      "vadd.f32 s25, s25, s13\n\t"
      "vmul.f32 s26, s26, s8\n\t"
      "vadd.f32 s26, s26, s25\n\t"
      "vcmpe.f32 s26, s9\n\t"
      "vmrs   APSR_nzcv, fpscr\n\t"
      "blt    2f\n\t"
      "vsub.f32 s26, s26, s9\n\t"
      "vadd.f32 %[acc], %[acc], s10\n\t"
      "add    %[spikes], %[spikes], #1\n\t"
      "2:\n\t"
      "vmul.f32 s14, s16, %[x]\n\t"
      "vadd.f32 s14, s14, s17\n\t"
      "vcmpe.f32 s14, s3\n\t"
      "vmrs   APSR_nzcv, fpscr\n\t"
      "vselgt.f32 s14, s18, %[zero]\n\t"
      "vmul.f32 s27, s27, s19\n\t"
      "vadd.f32 s27, s27, s14\n\t"
      "vmul.f32 s28, s28, s20\n\t"
      "vadd.f32 s28, s28, s27\n\t"
      "vcmpe.f32 s28, s21\n\t"
      "vmrs   APSR_nzcv, fpscr\n\t"
      "blt    3f\n\t"
      "vsub.f32 s28, s28, s21\n\t"
      "vadd.f32 %[acc], %[acc], s22\n\t"
      "add    %[spikes], %[spikes], #1\n\t"
      "3:\n\t"
      "vstmia %[np]!, {s25-s28}\n\t"
      "cmp    %[up], %[end]\n\t"
      "bne    1b\n\t"
      : [up] "+r"(up), [np] "+r"(np), [cp] "+r"(strata), [acc] "=&t"(acc), [spikes] "=&r"(spikes)
      : [end] "r"(end), [x] "t"(x), [u] "t"(u), [zero] "t"(zero), [one] "t"(one)
      : "s2", "s3", "s4", "s5", "s6", "s7", "s8", "s9", "s10", "s11", "s12", "s13", "s14", "s16", "s17", "s18",
        "s19", "s20", "s21", "s22", "s23", "s24", "s25", "s26", "s27", "s28", "cc", "memory");
  count = static_cast<int>(spikes);
  return acc;
}

// The IWTA pathway's loop with ctrhash32s draws: iwta_loop_m7 with the pair's two hashed draws replaced by
// its one stratified U (both units compare against it); everything after the encoder is the same code.
inline float iwta_loop_strat_m7(const UnitParams* up, const UnitParams* end, NeuronState* np, float* tp, float x,
                                float u, const float* strata, int& count) {
  float acc;
  const float zero = 0.0f, one = 1.0f;
  uint32_t spikes;
  __asm volatile(
      "vmov.f32 %[acc], %[zero]\n\t"
      "movs   %[spikes], #0\n\t"
      "1:\n\t"
      SNN_M7_STRAT_PAIR_U("s4", "s5")
      // unit 2k: b a w di dv th0 wo k B -> s8..s16; unit 2k+1 -> s17..s25
      "vldmia %[up]!, {s8-s16}\n\t"
      "vldmia %[up]!, {s17-s25}\n\t"
      "vmul.f32 s8, s8, %[x]\n\t"
      "vadd.f32 s8, s8, s9\n\t"
      "vcmpe.f32 s8, s4\n\t"
      "vmrs   APSR_nzcv, fpscr\n\t"
      "vselgt.f32 s6, %[one], %[zero]\n\t"
      "vmul.f32 s17, s17, %[x]\n\t"
      "vadd.f32 s17, s17, s18\n\t"
      "vcmpe.f32 s17, s4\n\t"
      "vmrs   APSR_nzcv, fpscr\n\t"
      "vselgt.f32 s7, %[one], %[zero]\n\t"
      SNN_M7_IWTA_PAIR_AFTER_ENCODER
      : [up] "+r"(up), [np] "+r"(np), [tp] "+r"(tp), [cp] "+r"(strata), [acc] "=&t"(acc),
        [spikes] "=&r"(spikes)
      : [end] "r"(end), [x] "t"(x), [u] "t"(u), [zero] "t"(zero), [one] "t"(one)
      : "s4", "s5", "s6", "s7", "s8", "s9", "s10", "s11", "s12", "s13", "s14", "s15", "s16", "s17", "s18", "s19",
        "s20", "s21", "s22", "s23", "s24", "s25", "s26", "s27", "s28", "s29", "s30", "cc", "memory");
  count = static_cast<int>(spikes);
  return acc;
}
#undef SNN_M7_STRAT_PAIR_U
#endif

template <class Draws>
constexpr bool kIsCtrHash = false;
template <>
constexpr bool kIsCtrHash<CtrHashDraws> = true;
template <class Draws>
constexpr bool kIsStratified = false;
template <>
constexpr bool kIsStratified<StratifiedDraws> = true;

// One plain LIF neuron (P, D: threshold fixed at theta0) with its encoder unit and uniform U.
template <bool kRecord>
inline void plain_unit(const UnitParams& u, NeuronState& state, uint8_t* enc_out, uint8_t* spk_out, float x,
                       float uniform, float& acc, int& count) {
  NeuronState n = state;
  float tuned = u.enc_slope * x;
  tuned = tuned + u.enc_offset;
  const bool enc = tuned > uniform;
  if (kRecord) *enc_out = enc;
  const float current = enc ? u.w_in : 0.0f;
  n.c = n.c * u.decay_i;
  n.c = n.c + current;
  n.v = n.v * u.decay_v;
  n.v = n.v + n.c;
  const bool spike = n.v >= u.theta0;
  if (spike) {
    n.v = n.v - u.theta0;
    acc = acc + u.w_out;
    ++count;
  }
  state = n;
  if (kRecord) *spk_out = spike;
}

// Plain LIF pathway (P, D). Units are processed in order j = 0..N-1 (a pair at a time), so the readout sum
// keeps the sequential order of the definition.
template <int N, bool kRecord, class Draws>
float pathway_step_plain(const PathwayParams<N>& p, PathwayState<N>& s, float x, Draws& draws_io) {
  Draws draws = draws_io;  // a local copy stays in registers
  draws.begin_pathway();
  float acc = 0.0f;
  int count = 0;
#ifdef SNN_M7_ASM
  if constexpr (!kRecord && kIsCtrHash<Draws>) {
    acc = plain_loop_m7(p.unit, p.unit + N, s.n, x, draws.base, draws.offset, count);
  } else if constexpr (!kRecord && kIsStratified<Draws>) {
    acc = plain_loop_strat_m7(p.unit, p.unit + N, s.n, x, draws.u, draws.strata, count);
  } else
#endif
  for (int j = 0; j < N; j += 2) {
    float u0, u1;
    draws.pair(j / 2, u0, u1);
    plain_unit<kRecord>(p.unit[j], s.n[j], &s.enc[j], &s.spk[j], x, u0, acc, count);
    plain_unit<kRecord>(p.unit[j + 1], s.n[j + 1], &s.enc[j + 1], &s.spk[j + 1], x, u1, acc, count);
  }
  draws_io = draws;
  s.spike_count = static_cast<uint16_t>(count);
  float y = s.y * p.tau;
  y = y + acc * p.one_minus_tau;
  s.y = y;
  float term = y * p.gain;
  return term * p.out_scale;
}

// IWTA pathway (I): both units of a pair drive both neurons; the counter moves the threshold. Pairs are
// processed together: both encoder spikes first, then neuron 2k, then 2k+1 (the readout order holds).
// With e in {0, 1}: f32(f32(e_j * w) + f32(e_q * w)) == w * (e_j + e_q) bit for bit (0, w or the exact 2w,
// zeros with the same sign), so the current is one multiply.
template <int N, bool kRecord, class Draws>
float pathway_step_iwta(const PathwayParams<N>& p, PathwayState<N>& s, float x, Draws& draws_io) {
  Draws draws = draws_io;
  draws.begin_pathway();
  float acc = 0.0f;
  int count = 0;
#ifdef SNN_M7_ASM
  if constexpr (!kRecord && kIsCtrHash<Draws>) {
    acc = iwta_loop_m7(p.unit, p.unit + N, s.n, s.t, x, draws.base, draws.offset, count);
  } else if constexpr (!kRecord && kIsStratified<Draws>) {
    acc = iwta_loop_strat_m7(p.unit, p.unit + N, s.n, s.t, x, draws.u, draws.strata, count);
  } else
#endif
  for (int j = 0; j < N; j += 2) {
    float u0, u1;
    draws.pair(j / 2, u0, u1);
    float tuned0 = p.unit[j].enc_slope * x;
    tuned0 = tuned0 + p.unit[j].enc_offset;
    const float e0 = tuned0 > u0 ? 1.0f : 0.0f;
    float tuned1 = p.unit[j + 1].enc_slope * x;
    tuned1 = tuned1 + p.unit[j + 1].enc_offset;
    const float e1 = tuned1 > u1 ? 1.0f : 0.0f;
    if (kRecord) {
      s.enc[j] = e0 != 0.0f;
      s.enc[j + 1] = e1 != 0.0f;
    }
    const float drive = e0 + e1;  // exact: 0, 1 or 2
    for (int h = 0; h < 2; ++h) {
      const int i = j + h;
      const UnitParams& u = p.unit[i];
      const float ej = h ? e1 : e0, eq = h ? e0 : e1;
      const float current = u.w_in * drive;
      float t = s.t[i] - ej;
      t = t + eq;
      t = clamp_counter(t, u.counter_bound);
      s.t[i] = t;
      float theta = u.thresh_add * t;
      theta = u.theta0 + theta;
      NeuronState n = s.n[i];
      n.c = n.c * u.decay_i;
      n.c = n.c + current;
      n.v = n.v * u.decay_v;
      n.v = n.v + n.c;
      const bool spike = n.v >= theta;
      if (spike) {
        n.v = n.v - theta;
        acc = acc + u.w_out;
        ++count;
      }
      s.n[i] = n;
      if (kRecord) s.spk[i] = spike;
    }
  }
  draws_io = draws;
  s.spike_count = static_cast<uint16_t>(count);
  float y = s.y * p.tau;
  y = y + acc * p.one_minus_tau;
  s.y = y;
  float term = y * p.gain;
  return term * p.out_scale;
}

template <int N, bool kRecord, class Draws>
float pathway_step(const PathwayParams<N>& p, PathwayState<N>& s, float x, Draws& draws, bool iwta) {
  return iwta ? pathway_step_iwta<N, kRecord>(p, s, x, draws) : pathway_step_plain<N, kRecord>(p, s, x, draws);
}

float scaled_input(uint8_t kind, float error, float measured, double scale) {
  const float u = kind == kInputMeasurement ? measured : error;
  return static_cast<float>(static_cast<double>(u) * scale);
}

}  // namespace

int network_draws_per_step(const Weights& weights) {
  int axes = 0;
  for (int a = 0; a < kAxes; ++a) axes += (weights.config.axis_mask >> a) & 1;
  return axes * kUnitsPerAxis;
}

void network_reset(Network& net) {
  for (int a = 0; a < kAxes; ++a) {
    pathway_reset(net.axes[a].p);
    pathway_reset(net.axes[a].i);
    pathway_reset(net.axes[a].d);
  }
}

void network_init(Network& net, const Weights& weights) {
  net.weights = &weights;
  rng_init(net.rng, weights.config.rng_kind, weights.config.rng_seed);
  network_reset(net);
}

namespace {

template <bool kRecord, class Draws>
void step_axes(Network& net, const StepInput& in, StepOutput& out, Draws& draws) {
  const Weights& w = *net.weights;
  const NetworkConfig& cfg = w.config;
  for (int a = 0; a < kAxes; ++a) {
    for (int k = 0; k < kPathways; ++k) {
      out.terms[a][k] = 0.0f;
      out.spikes[a][k] = 0;
    }
    if (!((cfg.axis_mask >> a) & 1)) continue;
    const ParamSet& set = w.sets[cfg.axis_param_set[a]];
    AxisState& st = net.axes[a];
    const float error = in.setpoint[a] - in.measured[a];
    const float m = in.measured[a];
    const float xp = scaled_input(cfg.input_kind[0], error, m, set.p.input_scale);
    out.terms[a][0] = pathway_step<kUnits[0], kRecord>(set.p, st.p, xp, draws, cfg.iwta_mask & 1);
    const float xi = scaled_input(cfg.input_kind[1], error, m, set.i.input_scale);
    out.terms[a][1] = pathway_step<kUnits[1], kRecord>(set.i, st.i, xi, draws, (cfg.iwta_mask >> 1) & 1);
    const float xd = scaled_input(cfg.input_kind[2], error, m, set.d.input_scale);
    out.terms[a][2] = pathway_step<kUnits[2], kRecord>(set.d, st.d, xd, draws, (cfg.iwta_mask >> 2) & 1);
    out.spikes[a][0] = st.p.spike_count;
    out.spikes[a][1] = st.i.spike_count;
    out.spikes[a][2] = st.d.spike_count;
  }
}

template <bool kRecord>
void step_with_draws(Network& net, const StepInput& in, StepOutput& out) {
  if (net.rng.kind == kRngCtrHash32) {
    CtrHashDraws draws = {ctrhash_mix(net.rng.step ^ net.rng.seed), 0};
    net.rng.step += 1u;
    step_axes<kRecord>(net, in, out, draws);
  } else if (net.rng.kind == kRngCtrHash32S) {
    StratifiedDraws draws = {ctrhash_mix(net.rng.step ^ net.rng.seed), 0, net.rng.strata, 0.0f};
    net.rng.step += 1u;
    step_axes<kRecord>(net, in, out, draws);
  } else {
    rng_fill_step(net.rng, net.draws, network_draws_per_step(*net.weights));
    BufferDraws draws = {net.draws};
    step_axes<kRecord>(net, in, out, draws);
  }
}

}  // namespace

void network_step(Network& net, const StepInput& in, StepOutput& out) {
  if (net.record_spikes) {
    step_with_draws<true>(net, in, out);
  } else {
    step_with_draws<false>(net, in, out);
  }
}

}  // namespace snn
