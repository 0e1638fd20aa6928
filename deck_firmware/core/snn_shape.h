// The network shape the firmware is compiled for: unit counts of the P, I and D pathways. A blob of
// another shape is rejected at load ("wrong shape"); override with -DSNN_UNITS_P=... for other models.
#ifndef SNN_SHAPE_H
#define SNN_SHAPE_H

#ifndef SNN_UNITS_P
#define SNN_UNITS_P 80
#endif
#ifndef SNN_UNITS_I
#define SNN_UNITS_I 80
#endif
#ifndef SNN_UNITS_D
#define SNN_UNITS_D 160
#endif

namespace snn {

constexpr int kAxes = 3;      // roll, pitch, yaw
constexpr int kPathways = 3;  // P, I, D
constexpr int kMaxParamSets = 3;
constexpr int kUnits[kPathways] = {SNN_UNITS_P, SNN_UNITS_I, SNN_UNITS_D};
constexpr int kUnitsPerAxis = SNN_UNITS_P + SNN_UNITS_I + SNN_UNITS_D;
constexpr int kMaxDrawsPerStep = kAxes * kUnitsPerAxis;

static_assert(SNN_UNITS_P >= 2 && SNN_UNITS_P % 2 == 0, "P needs an even unit count >= 2");
static_assert(SNN_UNITS_I >= 2 && SNN_UNITS_I % 2 == 0, "I needs an even unit count >= 2");
static_assert(SNN_UNITS_D >= 2 && SNN_UNITS_D % 2 == 0, "D needs an even unit count >= 2");

}  // namespace snn

#endif
