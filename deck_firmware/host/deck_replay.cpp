// deck_replay: runs the core on a blob and an input file, one step per line, and prints what each step
// produced; the parity tests compare this with the Python reference and the authors' golden traces.
//
//   deck_replay [--wire] [--internal AXIS] BLOB INPUT
//
// INPUT: one step per line, 7 whitespace-separated fields: `reset r_roll r_pitch r_yaw m_roll m_pitch m_yaw`.
//   reset 1 resets the network and zeroes the step's inputs (as a disarmed frame does). Without --wire the rates are
//   f32 deg/s (any strtof syntax; %.9g round-trips exactly); with --wire they are int16 wire values in
//   0.1 deg/s, converted exactly as the deck converts a UART request.
// OUTPUT: one line per step: the 9 terms (roll P I D, pitch P I D, yaw P I D) as %.9g (with --wire: the
//   int16 values the reply would carry), then the 9 hidden spike counts. --internal AXIS (0..2) appends,
//   for that axis and each pathway P, I, D: encoder spikes and hidden spikes as 0/1 strings and y (%.9g).
// Exit status: 0 ok, 2 bad usage, bad input (file and line named) or rejected blob (status named).
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../core/blob.h"
#include "../core/network.h"
#include "../protocol/cf_deck_uart.h"

namespace {

snn::Weights g_weights;
snn::Network g_net;
uint8_t g_blob[snn::kBlobMaxSize + 1];

template <int N>
void print_internal(const snn::PathwayState<N>& s) {
  char buf[N + 1];
  for (int j = 0; j < N; ++j) buf[j] = s.enc[j] ? '1' : '0';
  buf[N] = 0;
  printf(" %s", buf);
  for (int j = 0; j < N; ++j) buf[j] = s.spk[j] ? '1' : '0';
  printf(" %s %.9g", buf, static_cast<double>(s.y));
}

}  // namespace

int main(int argc, char** argv) {
  bool wire = false;
  int internal_axis = -1;
  int arg = 1;
  for (; arg < argc && argv[arg][0] == '-'; ++arg) {
    if (!strcmp(argv[arg], "--wire")) {
      wire = true;
    } else if (!strcmp(argv[arg], "--internal") && arg + 1 < argc) {
      internal_axis = atoi(argv[++arg]);
      if (internal_axis < 0 || internal_axis > 2) {
        fprintf(stderr, "deck_replay: --internal needs an axis 0..2\n");
        return 2;
      }
    } else {
      fprintf(stderr, "deck_replay: unknown option %s\n", argv[arg]);
      return 2;
    }
  }
  if (argc - arg != 2) {
    fprintf(stderr, "usage: deck_replay [--wire] [--internal AXIS] BLOB INPUT\n");
    return 2;
  }
  const char* blob_path = argv[arg];
  const char* input_path = argv[arg + 1];
  FILE* bf = fopen(blob_path, "rb");
  if (!bf) {
    fprintf(stderr, "deck_replay: cannot open blob %s\n", blob_path);
    return 2;
  }
  const size_t blob_len = fread(g_blob, 1, sizeof(g_blob), bf);
  fclose(bf);
  snn::BlobInfo info;
  const snn::BlobStatus st = snn::blob_load(g_blob, blob_len, &g_weights, &info);
  if (st != snn::kBlobOk) {
    fprintf(stderr, "deck_replay: %s: blob rejected: %s (status %d)\n", blob_path, snn::blob_status_name(st), st);
    return 2;
  }
  snn::network_init(g_net, g_weights);
  g_net.record_spikes = internal_axis >= 0;
  FILE* in = fopen(input_path, "r");
  if (!in) {
    fprintf(stderr, "deck_replay: cannot open input %s\n", input_path);
    return 2;
  }
  char line[512];
  long line_no = 0;
  snn::StepInput step_in;
  snn::StepOutput out;
  while (fgets(line, sizeof(line), in)) {
    ++line_no;
    char* p = line;
    char* end = nullptr;
    const long reset = strtol(p, &end, 10);
    bool ok = end != p && (reset == 0 || reset == 1);
    float values[6];
    for (int k = 0; ok && k < 6; ++k) {
      p = end;
      if (wire) {
        const long v = strtol(p, &end, 10);
        ok = end != p && v >= -32768 && v <= 32767;
        values[k] = cfdeck_rate_from_wire(static_cast<int16_t>(v));
      } else {
        values[k] = strtof(p, &end);
        ok = end != p;
      }
    }
    if (!ok) {
      fprintf(stderr, "deck_replay: %s line %ld: expected `reset` (0/1) and 6 rates\n", input_path, line_no);
      fclose(in);
      return 2;
    }
    for (int a = 0; a < 3; ++a) {
      step_in.setpoint[a] = values[a];
      step_in.measured[a] = values[3 + a];
    }
    if (reset) {
      // As a disarmed frame on the deck: reset, then the step runs with zero inputs (docs/network.md).
      snn::network_reset(g_net);
      step_in = snn::StepInput{};
    }
    snn::network_step(g_net, step_in, out);
    for (int a = 0; a < 3; ++a) {
      for (int k = 0; k < 3; ++k) {
        if (wire) {
          printf(a + k ? " %d" : "%d", cfdeck_sat_i16(out.terms[a][k]));
        } else {
          printf(a + k ? " %.9g" : "%.9g", static_cast<double>(out.terms[a][k]));
        }
      }
    }
    for (int a = 0; a < 3; ++a) {
      for (int k = 0; k < 3; ++k) printf(" %u", out.spikes[a][k]);
    }
    if (internal_axis >= 0) {
      const snn::AxisState& s = g_net.axes[internal_axis];
      print_internal(s.p);
      print_internal(s.i);
      print_internal(s.d);
    }
    putchar('\n');
  }
  fclose(in);
  return 0;
}
