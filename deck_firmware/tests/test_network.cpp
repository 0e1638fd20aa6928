// The step against hand-computed traces (every value below is exact in binary, worked out on paper from
// docs/network.md), the reset rule and the draw order.
#include <math.h>
#include <string.h>

#include <cmath>

#include "../core/network.h"
#include "check.h"

namespace {

template <int N>
void fill_pathway(snn::PathwayParams<N>& p, double scale, float slope_even, float slope_odd, float offset, float w,
                  float di, float dv, float k, float bound, float wo_even, float wo_odd, float tau, float gain,
                  float out) {
  p.input_scale = scale;
  p.tau = tau;
  p.one_minus_tau = 1.0f - tau;
  p.gain = gain;
  p.out_scale = out;
  for (int j = 0; j < N; ++j) {
    snn::UnitParams& u = p.unit[j];
    u.enc_offset = offset;
    u.enc_slope = j % 2 ? slope_odd : slope_even;
    u.w_in = w;
    u.decay_i = di;
    u.decay_v = dv;
    u.theta0 = 1.0f;
    u.thresh_add = k;
    u.counter_bound = bound;
    u.w_out = j % 2 ? wo_odd : wo_even;
  }
}

snn::Weights g_w;
snn::Network g_net;

void hand_weights(uint8_t axis_mask) {
  memset(&g_w, 0, sizeof(g_w));
  g_w.config = {snn::kRngCtrHash32, axis_mask, 1, 0b010, {0, 0, 0}, {0, 0, 1}, 99};
  // P: every encoder unit always fires (tuned = 2 > U); w 0.5, decays 0.5, readout 0.25 per spike.
  fill_pathway(g_w.sets[0].p, 1.0, 0, 0, 2.0f, 0.5f, 0.5f, 0.5f, 0, 0, 0.25f, 0.25f, 0.5f, 2.0f, -100.0f);
  // I: x = 1, even units fire always, odd never; k 0.25, bound 2; no leak.
  fill_pathway(g_w.sets[0].i, 1.0, 1.0f, -1.0f, 0.5f, 0.5f, 0, 0, 0.25f, 2.0f, 1.0f, -1.0f, 0, 1.0f, 1.0f);
  // D: tuned = 0 never exceeds U: silent.
  fill_pathway(g_w.sets[0].d, 1.0, 0, 0, 0, 0.5f, 0.5f, 0.5f, 0, 0, 1.0f, -1.0f, 0.5f, 1.0f, 1.0f);
}

}  // namespace

TEST(network_hand_trace_plain_and_iwta) {
  hand_weights(0b001);
  snn::network_init(g_net, g_w);
  snn::StepInput in = {{1.0f, 0, 0}, {0, 0, 0}};  // error 1 deg/s on roll
  snn::StepOutput out;
  const float want_p[4] = {-0.0f, -2000.0f, -1000.0f, -2500.0f};
  const float want_i[4] = {0.0f, 40.0f, 40.0f, 40.0f};
  const float want_theta_even[4] = {0.75f, 0.5f, 0.5f, 0.5f};
  const float want_theta_odd[4] = {1.25f, 1.5f, 1.5f, 1.5f};
  for (int s = 0; s < 4; ++s) {
    snn::network_step(g_net, in, out);
    CHECK(out.terms[0][0] == want_p[s]);
    CHECK(out.terms[0][1] == want_i[s]);
    CHECK(out.terms[0][2] == 0.0f);
    CHECK(0.25f * g_net.axes[0].i.t[0] + 1.0f == want_theta_even[s]);
    CHECK(0.25f * g_net.axes[0].i.t[1] + 1.0f == want_theta_odd[s]);
    CHECK_EQ(out.spikes[0][0], (s == 1 || s == 3) ? 80 : 0);
    CHECK_EQ(out.spikes[0][1], s ? 40 : 0);
    CHECK_EQ(out.spikes[0][2], 0);
    CHECK(out.terms[1][0] == 0.0f && out.terms[2][1] == 0.0f);  // inactive axes
  }
  CHECK(g_net.axes[0].p.n[0].v == 0.375f);
  CHECK(g_net.axes[0].i.t[0] == -2.0f);  // clamped at -B
  CHECK(g_net.axes[0].i.t[1] == 2.0f);   // clamped at +B
  CHECK(g_net.axes[0].p.y == 12.5f);
  CHECK(std::signbit(-0.0f));
  CHECK_EQ(g_net.rng.step, 4u);
  CHECK_EQ(snn::network_draws_per_step(g_w), 320);
}

TEST(network_reset_keeps_generator_and_step_runs) {
  hand_weights(0b001);
  snn::network_init(g_net, g_w);
  snn::StepInput in = {{1.0f, 0, 0}, {0, 0, 0}};
  snn::StepOutput out;
  for (int s = 0; s < 3; ++s) snn::network_step(g_net, in, out);
  snn::network_reset(g_net);
  CHECK_EQ(g_net.rng.step, 3u);
  CHECK(g_net.axes[0].i.t[0] == 0.0f && g_net.axes[0].i.n[0].c == 0.0f && g_net.axes[0].p.y == 0.0f);
  snn::network_step(g_net, in, out);  // behaves as step 1 again
  CHECK(out.terms[0][0] == -0.0f && out.terms[0][1] == 0.0f);
  CHECK(g_net.axes[0].p.n[5].c == 0.5f && g_net.axes[0].i.t[0] == -1.0f);
  CHECK_EQ(g_net.rng.step, 4u);
}

TEST(network_draw_order_axes_then_pathways_then_units) {
  hand_weights(0b101);  // roll and yaw: yaw's draws follow roll's directly
  g_net.record_spikes = true;
  g_w.config.axis_param_set[2] = 0;
  fill_pathway(g_w.sets[0].p, 1.0, 0, 0, 0.5f, 0.5f, 0.5f, 0.5f, 0, 0, 0.25f, 0.25f, 0.5f, 2.0f, -100.0f);
  fill_pathway(g_w.sets[0].d, 1.0, 0, 0, 0.5f, 0.5f, 0.5f, 0.5f, 0, 0, 1.0f, -1.0f, 0.5f, 1.0f, 1.0f);
  snn::network_init(g_net, g_w);
  snn::StepInput in = {};
  snn::StepOutput out;
  for (int s = 0; s < 3; ++s) {
    snn::network_step(g_net, in, out);
    const uint32_t base = snn::ctrhash_mix(static_cast<uint32_t>(s) ^ 99u);
    auto enc_expected = [&](int k) {
      const float u = static_cast<float>(snn::ctrhash_mix(base + k * snn::kCtrHashGamma) >> 8) * (1.0f / 16777216.0f);
      return 0.5f > u;
    };
    int mismatches = 0;
    for (int j = 0; j < SNN_UNITS_P; ++j) mismatches += g_net.axes[0].p.enc[j] != enc_expected(j);
    for (int j = 0; j < SNN_UNITS_D; ++j) {
      mismatches += g_net.axes[0].d.enc[j] != enc_expected(SNN_UNITS_P + SNN_UNITS_I + j);
      mismatches += g_net.axes[2].d.enc[j] != enc_expected(snn::kUnitsPerAxis + SNN_UNITS_P + SNN_UNITS_I + j);
    }
    CHECK_EQ(mismatches, 0);
  }
  CHECK_EQ(snn::network_draws_per_step(g_w), 2 * snn::kUnitsPerAxis);
}
