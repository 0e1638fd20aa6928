#include "blob.h"

#include <string.h>

#include "crc32.h"

namespace snn {

namespace {

uint16_t get_u16(const uint8_t* p) { return static_cast<uint16_t>(p[0] | (p[1] << 8)); }

uint32_t get_u32(const uint8_t* p) {
  return static_cast<uint32_t>(p[0]) | (static_cast<uint32_t>(p[1]) << 8) |
         (static_cast<uint32_t>(p[2]) << 16) | (static_cast<uint32_t>(p[3]) << 24);
}

float get_f32(const uint8_t* p) {
  const uint32_t bits = get_u32(p);
  float f;
  memcpy(&f, &bits, sizeof(f));
  return f;
}

double get_f64(const uint8_t* p) {
  const uint64_t bits = static_cast<uint64_t>(get_u32(p)) | (static_cast<uint64_t>(get_u32(p + 4)) << 32);
  double d;
  memcpy(&d, &bits, sizeof(d));
  return d;
}

// Finite test on the bit pattern (exponent not all ones), so it holds under any float optimisation flags.
bool finite_f32_bits(uint32_t bits) { return (bits & 0x7F800000u) != 0x7F800000u; }
bool finite_f64_at(const uint8_t* p) { return (get_u32(p + 4) & 0x7FF00000u) != 0x7FF00000u; }

bool all_zero(const uint8_t* p, size_t n) {
  for (size_t i = 0; i < n; ++i) {
    if (p[i]) return false;
  }
  return true;
}

// Array order inside a pathway (docs/weights-format.md).
enum ArrayIndex { kEncOffset, kEncSlope, kWIn, kDecayI, kDecayV, kTheta0, kThreshAdd, kCounterBound, kWOut };
constexpr int kArrays = 9;

BlobStatus check_pathway(const uint8_t* p, uint32_t n) {
  if (!all_zero(p + 20, 4)) return kBlobReservedNonZero;
  if (!finite_f64_at(p)) return kBlobNotFinite;
  for (int i = 0; i < 3; ++i) {
    if (!finite_f32_bits(get_u32(p + 8 + 4 * i))) return kBlobNotFinite;
  }
  const uint8_t* arrays = p + kBlobPathwayFixed;
  for (uint32_t k = 0; k < kArrays * n; ++k) {
    if (!finite_f32_bits(get_u32(arrays + 4 * k))) return kBlobNotFinite;
  }
  for (uint32_t j = 0; j < 2 * n; ++j) {  // decay_i then decay_v, adjacent in the layout
    const float d = get_f32(arrays + 4 * (kDecayI * n + j));
    if (!(d >= 0.0f && d <= 1.0f)) return kBlobBadDecay;
  }
  for (uint32_t j = 0; j < n; ++j) {
    if (!(get_f32(arrays + 4 * (kCounterBound * n + j)) >= 0.0f)) return kBlobBadCounterBound;
  }
  return kBlobOk;
}

template <int N>
const uint8_t* decode_pathway(const uint8_t* p, PathwayParams<N>& out) {
  out.input_scale = get_f64(p);
  out.tau = get_f32(p + 8);
  out.gain = get_f32(p + 12);
  out.out_scale = get_f32(p + 16);
  out.one_minus_tau = 1.0f - out.tau;
  // Blob array order -> the field of each unit record.
  float UnitParams::*const fields[kArrays] = {
      &UnitParams::enc_offset, &UnitParams::enc_slope,  &UnitParams::w_in,          &UnitParams::decay_i,
      &UnitParams::decay_v,    &UnitParams::theta0,     &UnitParams::thresh_add,    &UnitParams::counter_bound,
      &UnitParams::w_out,
  };
  const uint8_t* q = p + kBlobPathwayFixed;
  for (float UnitParams::*field : fields) {
    for (int j = 0; j < N; ++j, q += 4) out.unit[j].*field = get_f32(q);
  }
  return q;
}

}  // namespace

const char* blob_status_name(uint8_t status) {
  static const char* const kNames[] = {
      "ok",           "too short",         "bad magic",       "bad version",        "bad header size",
      "size mismatch", "bad crc",          "layout mismatch", "bad rng kind",       "bad axis mask",
      "bad param set count", "bad axis param set", "bad input kind", "bad units", "reserved non-zero",
      "not finite",   "bad decay",         "bad counter bound", "wrong shape",      "bad iwta mask",
  };
  return status < sizeof(kNames) / sizeof(kNames[0]) ? kNames[status] : "unknown";
}

BlobStatus blob_validate(const uint8_t* b, size_t len, BlobInfo* info) {
  if (len < kBlobMinSize) return kBlobTooShort;
  if (memcmp(b, "SNNW", 4) != 0) return kBlobBadMagic;
  if (get_u16(b + 4) != 1) return kBlobBadVersion;
  if (get_u16(b + 6) != kBlobHeaderSize) return kBlobBadHeaderSize;
  const uint32_t total = get_u32(b + 8);
  if (total != len) return kBlobSizeMismatch;
  const uint32_t crc = get_u32(b + total - 4);
  if (crc32(b, total - 4) != crc) return kBlobBadCrc;

  const uint8_t rng_kind = b[12], axis_mask = b[13], n_sets = b[14], iwta_mask = b[15];
  uint16_t units[kPathways];
  uint64_t units_sum = 0;
  for (int k = 0; k < kPathways; ++k) {
    units[k] = get_u16(b + 22 + 2 * k);
    units_sum += units[k];
  }
  const uint64_t implied = kBlobHeaderSize +
                           static_cast<uint64_t>(n_sets) * (kPathways * kBlobPathwayFixed + kBlobPerUnit * units_sum) + 4;
  if (implied != total) return kBlobLayoutMismatch;
  if (rng_kind > kRngCtrHash32S) return kBlobBadRngKind;
  if (axis_mask == 0 || axis_mask > 7) return kBlobBadAxisMask;
  if (n_sets == 0 || n_sets > kMaxParamSets) return kBlobBadParamSetCount;
  for (int a = 0; a < kAxes; ++a) {
    if (((axis_mask >> a) & 1) && b[16 + a] >= n_sets) return kBlobBadAxisParamSet;
  }
  for (int k = 0; k < kPathways; ++k) {
    if (b[19 + k] > kInputMeasurement) return kBlobBadInputKind;
  }
  for (int k = 0; k < kPathways; ++k) {
    if (units[k] == 0 || units[k] % 2) return kBlobBadUnits;
  }
  if (iwta_mask > 7) return kBlobBadIwtaMask;
  if (!all_zero(b + 33, 3) || !all_zero(b + 52, 12)) return kBlobReservedNonZero;

  // The compiled shape before the values: a blob for another build is reported as that, not as whatever
  // its arrays look like when read with this build's offsets.
  for (int k = 0; k < kPathways; ++k) {
    if (units[k] != kUnits[k]) return kBlobWrongShape;
  }
  const uint8_t* p = b + kBlobHeaderSize;
  for (int s = 0; s < n_sets; ++s) {
    for (int k = 0; k < kPathways; ++k) {
      const BlobStatus st = check_pathway(p, units[k]);
      if (st != kBlobOk) return st;
      p += kBlobPathwayFixed + kBlobPerUnit * units[k];
    }
  }
  if (info) {
    info->total_size = total;
    info->crc = crc;
    info->rng_kind = rng_kind;
    info->axis_mask = axis_mask;
    info->n_param_sets = n_sets;
    for (int k = 0; k < kPathways; ++k) info->n_units[k] = units[k];
    info->rng_seed = get_u32(b + 28);
    memcpy(info->model_id, b + 36, 16);
  }
  return kBlobOk;
}

BlobStatus blob_load(const uint8_t* b, size_t len, Weights* out, BlobInfo* info) {
  const BlobStatus st = blob_validate(b, len, info);
  if (st != kBlobOk) return st;
  NetworkConfig& cfg = out->config;
  cfg.rng_kind = b[12];
  cfg.axis_mask = b[13];
  cfg.n_param_sets = b[14];
  cfg.iwta_mask = b[15];
  for (int a = 0; a < kAxes; ++a) {
    // Inactive axes may name any set; point them at set 0 so every index stays in range.
    cfg.axis_param_set[a] = ((cfg.axis_mask >> a) & 1) ? b[16 + a] : 0;
  }
  for (int k = 0; k < kPathways; ++k) cfg.input_kind[k] = b[19 + k];
  cfg.rng_seed = get_u32(b + 28);
  const uint8_t* p = b + kBlobHeaderSize;
  for (int s = 0; s < cfg.n_param_sets; ++s) {
    p = decode_pathway(p, out->sets[s].p);
    p = decode_pathway(p, out->sets[s].i);
    p = decode_pathway(p, out->sets[s].d);
  }
  return kBlobOk;
}

}  // namespace snn
