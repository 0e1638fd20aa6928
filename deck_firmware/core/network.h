// The spiking rate controller: one control step exactly as docs/network.md defines it (f32, in the order
// written, no fused multiply-add: every parity build uses -ffp-contract=off).
//
// Per axis (roll, pitch, yaw, active ones only) and pathway (P, I, D), with input u:
//   x = f32(f64(u) * S)                                       u = f32(r - m) (error) or m (measurement)
//   encoder  tuned_j = f32(f32(b_j * x) + a_j);  e_j = tuned_j > U_j
//   current  P/D: I_j = e_j ? w_j : 0
//            IWTA: I_j = f32(f32(e_j * w_j) + f32(e_q * w_j)),  q = j ^ 1 (pair partner)
//                  t_j = clamp(f32(f32(t_j - e_j) + e_q), -B_j, B_j);  theta_j = f32(theta0_j + f32(k_j * t_j))
//   LIF      c_j = f32(f32(c_j * di_j) + I_j);  v_j = f32(f32(v_j * dv_j) + c_j)
//            s_j = v_j >= theta_j; if s_j: v_j = f32(v_j - theta_j)
//   readout  acc = sum_j f32(wo_j * s_j) (sequential);  y = f32(f32(y * tau) + f32(acc * f32(1 - tau)))
//            term = f32(f32(y * g) * O)
// Reset: c, v, t, s, y = 0, theta = theta0; the generator is untouched and the step still draws.
#ifndef SNN_NETWORK_H
#define SNN_NETWORK_H

#include <stdint.h>

#include "rng.h"
#include "snn_shape.h"

namespace snn {

enum InputKind : uint8_t { kInputError = 0, kInputMeasurement = 1 };

// One unit's parameters (encoder unit j and LIF neuron j), in the order the step reads them, so that a
// unit is one contiguous 36-byte record (one load-multiple on the M7). The blob stores them per array.
struct UnitParams {
  float enc_slope;
  float enc_offset;
  float w_in;
  float decay_i;
  float decay_v;
  float theta0;
  float w_out;
  float thresh_add;     // k (0 without IWTA)
  float counter_bound;  // B (0 without IWTA)
};

template <int N>
struct PathwayParams {
  double input_scale;
  float tau;
  float one_minus_tau;  // f32(1 - tau), computed once at load
  float gain;
  float out_scale;
  UnitParams unit[N];
};

struct ParamSet {
  PathwayParams<SNN_UNITS_P> p;
  PathwayParams<SNN_UNITS_I> i;
  PathwayParams<SNN_UNITS_D> d;
};

struct NetworkConfig {
  uint8_t rng_kind;
  uint8_t axis_mask;
  uint8_t n_param_sets;
  uint8_t iwta_mask;
  uint8_t axis_param_set[kAxes];
  uint8_t input_kind[kPathways];
  uint32_t rng_seed;
};

// Everything a blob carries, decoded: what the network runs on.
struct Weights {
  NetworkConfig config;
  ParamSet sets[kMaxParamSets];
};

struct NeuronState {
  float c;  // synaptic current
  float v;  // membrane voltage
};

template <int N>
struct PathwayState {
  NeuronState n[N];
  float t[N];      // IWTA counter (0 elsewhere); the threshold is theta0 + k * t, derived, not stored
  uint8_t enc[N];  // encoder spikes of the last step (only while Network::record_spikes)
  uint8_t spk[N];  // hidden spikes of the last step (only while Network::record_spikes)
  float y;         // leaky-integrator state, before gain and output scale
  uint16_t spike_count;  // hidden spikes of the last step
};

struct AxisState {
  PathwayState<SNN_UNITS_P> p;
  PathwayState<SNN_UNITS_I> i;
  PathwayState<SNN_UNITS_D> d;
};

// Inputs of one step, per axis, in deg/s as the rate loop uses them (pitch measured = -gyro.y).
struct StepInput {
  float setpoint[kAxes];
  float measured[kAxes];
};

// Outputs of one step: terms[axis][P, I, D] in rate-PID command units (0 for inactive axes), and hidden
// spike counts per axis and pathway.
struct StepOutput {
  float terms[kAxes][kPathways];
  uint16_t spikes[kAxes][kPathways];
};

struct Network {
  const Weights* weights;
  bool record_spikes;  // keep the per-unit spike trains (enc, spk) for inspection; counts are always kept
  Rng rng;
  AxisState axes[kAxes];
  float draws[kMaxDrawsPerStep];  // mt19937's uniforms of the current step (ctrhash32/32s draw on the fly)
};

// Binds the network to weights (which must outlive it), seeds the generator from them, resets state.
// record_spikes is left as it was (zero-initialised globals: off).
void network_init(Network& net, const Weights& weights);
// Resets the neuron state (not the generator).
void network_reset(Network& net);
// Number of uniforms one step draws (active axes x units per axis).
int network_draws_per_step(const Weights& weights);
// One control step; never allocates or blocks.
void network_step(Network& net, const StepInput& in, StepOutput& out);

}  // namespace snn

#endif
