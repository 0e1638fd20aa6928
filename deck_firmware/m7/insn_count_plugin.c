/*
 * QEMU TCG plugin (plugin API version 1, as QEMU 7.2 expects): counts guest instructions executed inside
 * a set of address ranges, e.g. the functions of the network step taken from `arm-none-eabi-nm -S`.
 *
 *   -plugin insn_count.so,ranges=0x100-0x200:0x400-0x480,out=FILE
 *
 * At translation, every instruction whose address lies in a range gets an inline 64-bit add on a global
 * counter (single vCPU); at exit the count is written to FILE as "<count>\n". Debian's QEMU ships no
 * qemu-plugin.h, so the few v1 declarations used are restated here.
 */
#include <inttypes.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef uint64_t qemu_plugin_id_t;
struct qemu_plugin_tb;
struct qemu_plugin_insn;
typedef void (*qemu_plugin_vcpu_tb_trans_cb_t)(qemu_plugin_id_t id, struct qemu_plugin_tb *tb);
typedef void (*qemu_plugin_udata_cb_t)(qemu_plugin_id_t id, void *userdata);
enum qemu_plugin_op { QEMU_PLUGIN_INLINE_ADD_U64 };

void qemu_plugin_register_vcpu_tb_trans_cb(qemu_plugin_id_t id, qemu_plugin_vcpu_tb_trans_cb_t cb);
size_t qemu_plugin_tb_n_insns(const struct qemu_plugin_tb *tb);
struct qemu_plugin_insn *qemu_plugin_tb_get_insn(const struct qemu_plugin_tb *tb, size_t idx);
uint64_t qemu_plugin_insn_vaddr(const struct qemu_plugin_insn *insn);
void qemu_plugin_register_vcpu_insn_exec_inline(struct qemu_plugin_insn *insn, enum qemu_plugin_op op, void *ptr,
                                                uint64_t imm);
void qemu_plugin_register_atexit_cb(qemu_plugin_id_t id, qemu_plugin_udata_cb_t cb, void *userdata);

__attribute__((visibility("default"))) int qemu_plugin_version = 1;

#define MAX_RANGES 64
static uint64_t range_lo[MAX_RANGES], range_hi[MAX_RANGES];
static int n_ranges;
static uint64_t count;
static char out_path[512];

static int in_ranges(uint64_t addr) {
  for (int i = 0; i < n_ranges; ++i) {
    if (addr >= range_lo[i] && addr < range_hi[i]) return 1;
  }
  return 0;
}

static void on_tb_translate(qemu_plugin_id_t id, struct qemu_plugin_tb *tb) {
  (void)id;
  const size_t n = qemu_plugin_tb_n_insns(tb);
  for (size_t i = 0; i < n; ++i) {
    struct qemu_plugin_insn *insn = qemu_plugin_tb_get_insn(tb, i);
    if (in_ranges(qemu_plugin_insn_vaddr(insn))) {
      qemu_plugin_register_vcpu_insn_exec_inline(insn, QEMU_PLUGIN_INLINE_ADD_U64, &count, 1);
    }
  }
}

static void plugin_exit(qemu_plugin_id_t id, void *userdata) {
  (void)id;
  (void)userdata;
  FILE *f = out_path[0] ? fopen(out_path, "w") : stderr;
  if (!f) return;
  fprintf(f, "%" PRIu64 "\n", count);
  if (f != stderr) fclose(f);
}

static int parse_ranges(const char *spec) {
  const char *p = spec;
  while (*p && n_ranges < MAX_RANGES) {
    char *end;
    const uint64_t lo = strtoull(p, &end, 0);
    if (*end != '-') return -1;
    const uint64_t hi = strtoull(end + 1, &end, 0);
    if (hi <= lo) return -1;
    range_lo[n_ranges] = lo;
    range_hi[n_ranges] = hi;
    ++n_ranges;
    if (*end == ':') ++end;
    else if (*end) return -1;
    p = end;
  }
  return n_ranges ? 0 : -1;
}

__attribute__((visibility("default"))) int qemu_plugin_install(qemu_plugin_id_t id, const void *info, int argc,
                                                               char **argv) {
  (void)info;
  for (int i = 0; i < argc; ++i) {
    if (!strncmp(argv[i], "ranges=", 7)) {
      if (parse_ranges(argv[i] + 7) != 0) {
        fprintf(stderr, "insn_count: bad ranges '%s' (want lo-hi:lo-hi...)\n", argv[i] + 7);
        return -1;
      }
    } else if (!strncmp(argv[i], "out=", 4)) {
      snprintf(out_path, sizeof(out_path), "%s", argv[i] + 4);
    } else {
      fprintf(stderr, "insn_count: unknown argument '%s'\n", argv[i]);
      return -1;
    }
  }
  if (!n_ranges) {
    fprintf(stderr, "insn_count: give ranges=lo-hi[:lo-hi...]\n");
    return -1;
  }
  qemu_plugin_register_vcpu_tb_trans_cb(id, on_tb_translate);
  qemu_plugin_register_atexit_cb(id, plugin_exit, NULL);
  return 0;
}
