// bench_step: runs the network step on the compiled-in default weights with a deterministic input, so
// that callgrind can count instructions inside snn::network_step (scripts/bench.py does this).
//
//   bench_step [--rng mt19937|ctrhash32|ctrhash32s] [--steps N] [--spikes 1]
// Prints a checksum of the outputs (so the work cannot be optimised away) and the step count. With
// --spikes 1 it records the spike trains and first prints, per step, the 960 hidden spikes (axes roll,
// pitch, yaw; pathways P, I, D; units in order) as hex digits of 4 spikes each, lowest unit in the top bit,
// so that two builds can be compared spike by spike (scripts/bench.py: the FMA variant).
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "default_weights.h"  // generated from models/default into build/generated (Makefile)
#include "../core/blob.h"
#include "../core/network.h"

static snn::Weights g_weights;

static_assert(SNN_UNITS_P % 4 == 0 && SNN_UNITS_I % 4 == 0 && SNN_UNITS_D % 4 == 0, "4 spikes per hex digit");

static void print_bits(const uint8_t* spk, int n) {
  for (int j = 0; j < n; j += 4) {
    putchar("0123456789abcdef"[spk[j] << 3 | spk[j + 1] << 2 | spk[j + 2] << 1 | spk[j + 3]]);
  }
}

static void print_spikes(const snn::Network& net) {
  for (const snn::AxisState& a : net.axes) {
    print_bits(a.p.spk, SNN_UNITS_P);
    print_bits(a.i.spk, SNN_UNITS_I);
    print_bits(a.d.spk, SNN_UNITS_D);
  }
  putchar('\n');
}
static snn::Network g_net;

int main(int argc, char** argv) {
  int steps = 2000;
  int rng = -1;
  bool spikes = false;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!strcmp(argv[i], "--steps")) {
      steps = atoi(argv[i + 1]);
    } else if (!strcmp(argv[i], "--rng")) {
      rng = !strcmp(argv[i + 1], "mt19937")      ? snn::kRngMt19937
            : !strcmp(argv[i + 1], "ctrhash32s") ? snn::kRngCtrHash32S
                                                 : snn::kRngCtrHash32;
    } else if (!strcmp(argv[i], "--spikes")) {
      spikes = atoi(argv[i + 1]) != 0;
    }
  }
  if (snn::blob_load(snn_default_blob, SNN_DEFAULT_BLOB_SIZE, &g_weights, nullptr) != snn::kBlobOk) {
    fprintf(stderr, "bench_step: default blob invalid\n");
    return 1;
  }
  if (rng >= 0) g_weights.config.rng_kind = static_cast<uint8_t>(rng);
  snn::network_init(g_net, g_weights);
  g_net.record_spikes = spikes;
  snn::StepInput in = {};
  snn::StepOutput out;
  double checksum = 0.0;
  for (int s = 0; s < steps; ++s) {
    // A slow triangle sweep of errors of +-100 deg/s: the encoder and neurons see their whole range.
    const float phase = static_cast<float>(s % 400) / 100.0f;
    const float tri = phase < 2.0f ? phase - 1.0f : 3.0f - phase;
    for (int a = 0; a < 3; ++a) {
      in.setpoint[a] = 100.0f * tri;
      in.measured[a] = -40.0f * tri + 10.0f * static_cast<float>(a);
    }
    snn::network_step(g_net, in, out);
    if (spikes) print_spikes(g_net);
    for (int a = 0; a < 3; ++a) checksum += out.terms[a][0] + out.terms[a][1] + out.terms[a][2];
  }
  static const char* const kRngNames[] = {"mt19937", "ctrhash32", "ctrhash32s"};
  const uint8_t kind = g_weights.config.rng_kind;
  printf("{\"steps\": %d, \"rng\": \"%s\", \"checksum\": %.17g}\n", steps, kind < 3 ? kRngNames[kind] : "?",
         checksum);
  return 0;
}
