/*
 * Encoder side of the app-channel stream parity test (tests/cf_patch/test_appstream.py).
 * stdin, one sample per line: index armed snn_axes sp_roll sp_pitch sp_yaw m_roll m_pitch m_yaw (deg/s,
 * floats as %a or decimal, "nan" allowed); stdout: each completed packet as hex, one per line.
 */
#include <stdio.h>

#include "snn_stream.h"

int main(void) {
  snn_stream_packer_t packer;
  snn_stream_init(&packer);
  unsigned index, armed, axes;
  float sp[3], m[3];
  while (scanf("%u %u %u %f %f %f %f %f %f", &index, &armed, &axes, &sp[0], &sp[1], &sp[2], &m[0], &m[1],
               &m[2]) == 9) {
    snn_stream_sample_t s;
    snn_stream_make_sample(&s, sp, m, (int)armed, (uint8_t)axes);
    uint8_t out[SNN_STREAM_PACKET_LEN];
    if (snn_stream_push(&packer, (uint16_t)index, &s, out)) {
      for (unsigned i = 0; i < SNN_STREAM_PACKET_LEN; ++i) printf("%02x", out[i]);
      printf("\n");
    }
  }
  printf("discarded %u\n", (unsigned)packer.discarded);
  return 0;
}
