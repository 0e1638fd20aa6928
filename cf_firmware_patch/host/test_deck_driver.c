/*
 * Host test of snn_teensy_deck.c, the firmware driver itself, against the stand-ins in fw_standins/.
 * A fake deck on the other end of the fake UART parses the requests with the shared protocol and answers.
 * The link-loss failsafe task runs against a fake radio link, supervisor and commander.
 *
 *   test_deck_driver            run the tests
 *   test_deck_driver --toc      print the log and param entries the driver registers, in order:
 *                               group.name kind type [boot value of a parameter]
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "host_fw.h"

#include "cf_deck_uart.h"
#include "snn_failsafe.h"
#include "snn_link.h"
#include "snn_rate_hook.h"
#include "snn_stream.h"

#include "check.h"

/* ---- stand-in state ---- */
static uint64_t clock_us;
static jmp_buf block_point;
static int critical_depth;

struct host_queue {
  char name[32];
  int length, item_size, head, count;
  uint8_t storage[16 * 64];
};
static struct host_queue queues[4];
static int n_queues;

struct host_task {
  const char *name;
  void (*fn)(void *);
  uint32_t stack_depth;
  int priority;
};
typedef struct host_task host_task_t;
static host_task_t tasks[4];
static int n_tasks;

static uint8_t to_deck[4096];
static int to_deck_len;
static uint8_t from_deck[4096];
static int from_deck_head, from_deck_len;
static uint32_t uart_baud;

static uint8_t app_packets[512][32];
static int app_packet_len[512];
static int n_app_packets;
static int app_channel_full;

/* the failsafe's view of the firmware */
static int radio_connected = 1;
static int flying = 0;
static float height_m = 0.0f;
static int relax_calls, land_calls, relaxed_before_land;
static float land_height, land_duration;

uint64_t usecTimestamp(void) { return clock_us; }
void vTaskDelay(TickType_t ticks) {
  (void)ticks;
  longjmp(block_point, 1);
}
static ControllerType controller_type = ControllerTypePID;
ControllerType controllerGetType(void) { return controller_type; }
bool crtpIsConnected(void) { return radio_connected; }
bool supervisorIsFlying(void) { return flying; }
void commanderRelaxPriority(void) { relax_calls++; }
int crtpCommanderHighLevelLand(const float absoluteHeight_m, const float duration_s) {
  land_calls++;
  relaxed_before_land = relax_calls == land_calls;
  land_height = absoluteHeight_m;
  land_duration = duration_s;
  return 0;
}
logVarId_t logGetVarId(const char *group, const char *name) {
  return strcmp(group, "stateEstimate") == 0 && strcmp(name, "z") == 0 ? 42u : 0xFFFFu;
}
float logGetFloat(logVarId_t varid) { return varid == 42u ? height_m : -1.0f; }
void host_enter_critical(void) { critical_depth++; }
void host_exit_critical(void) { critical_depth--; }
void host_debug_print(const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  if (getenv("HOST_DEBUG")) vprintf(fmt, ap);
  va_end(ap);
}

static xQueueHandle host_queue_create(const char *name, int length, int item_size) {
  struct host_queue *q = &queues[n_queues++];
  snprintf(q->name, sizeof(q->name), "%s", name);
  q->length = length;
  q->item_size = item_size;
  if (length * item_size > (int)sizeof(q->storage)) {
    printf("stand-in queue %s too large\n", name);
    exit(2);
  }
  return q;
}

BaseType_t xQueueSend(xQueueHandle q, const void *item, TickType_t ticks) {
  (void)ticks; /* the driver only sends with timeout 0 */
  if (q->count == q->length) return pdFALSE;
  memcpy(q->storage + ((q->head + q->count) % q->length) * q->item_size, item, (size_t)q->item_size);
  q->count++;
  return pdTRUE;
}

BaseType_t xQueueReceive(xQueueHandle q, void *item, TickType_t ticks) {
  if (q->count == 0) {
    if (ticks == 0) return pdFALSE;
    longjmp(block_point, 1); /* the task would block: back to the harness */
  }
  memcpy(item, q->storage + q->head * q->item_size, (size_t)q->item_size);
  q->head = (q->head + 1) % q->length;
  q->count--;
  return pdTRUE;
}

QueueHandle_t xQueueCreateStatic(UBaseType_t uxQueueLength, UBaseType_t uxItemSize, uint8_t *pucQueueStorage,
                                 StaticQueue_t *pxQueueBuffer) {
  if (pucQueueStorage == NULL || pxQueueBuffer == NULL) return NULL;
  return host_queue_create("snnTxQueue", (int)uxQueueLength, (int)uxItemSize);
}

TaskHandle_t xTaskCreateStatic(TaskFunction_t pxTaskCode, const char *const pcName, const uint32_t ulStackDepth,
                               void *const pvParameters, UBaseType_t uxPriority, StackType_t *const puxStackBuffer,
                               StaticTask_t *const pxTaskBuffer) {
  (void)pvParameters;
  if (puxStackBuffer == NULL || pxTaskBuffer == NULL) return NULL;
  host_task_t *t = &tasks[n_tasks++];
  t->name = pcName;
  t->fn = pxTaskCode;
  t->stack_depth = ulStackDepth;
  t->priority = (int)uxPriority;
  return t;
}

static void run_task(const char *name) {
  void (*fn)(void *) = NULL;
  for (int i = 0; i < n_tasks; ++i) {
    if (strcmp(tasks[i].name, name) == 0) fn = tasks[i].fn;
  }
  if (fn == NULL) {
    printf("no task %s\n", name);
    exit(2);
  }
  if (setjmp(block_point) == 0) fn(NULL);
}

static void uart_init(uint32_t baud) { uart_baud = baud; }
static void uart_send(uint32_t size, const uint8_t *data) {
  memcpy(to_deck + to_deck_len, data, size);
  to_deck_len += (int)size;
}
static bool uart_get(uint8_t *c) {
  if (from_deck_head == from_deck_len) longjmp(block_point, 1);
  *c = from_deck[from_deck_head++];
  return true;
}
void uart1Init(uint32_t baudrate) { uart_init(baudrate); }
void uart1SendDmaIfAvailable(uint32_t size, uint8_t *data) { uart_send(size, data); }
bool uart1GetDataWithTimeout(uint8_t *c, uint32_t timeoutTicks) {
  (void)timeoutTicks;
  return uart_get(c);
}
void uart2Init(uint32_t baudrate) { uart_init(baudrate); }
void uart2SendData(uint32_t size, uint8_t *data) { uart_send(size, data); }
bool uart2GetCharWithTimeout(uint8_t *c, uint32_t timeoutTicks) {
  (void)timeoutTicks;
  return uart_get(c);
}

int appchannelSendDataPacket(void *data, size_t length) {
  if (app_channel_full || n_app_packets == 512) return 0;
  memcpy(app_packets[n_app_packets], data, length);
  app_packet_len[n_app_packets++] = (int)length;
  return pdTRUE;
}

/* ---- the TOC the driver registered ---- */
extern const host_toc_entry_t __start_host_toc[];
extern const host_toc_entry_t __stop_host_toc[];

static void *toc_find(char table, const char *group, const char *name) {
  const char *current = "";
  for (const host_toc_entry_t *e = __start_host_toc; e < __stop_host_toc; ++e) {
    if (e->table != (uint8_t)table) continue;
    if (e->entry == HOST_ENTRY_GROUP_START) current = e->name;
    if (e->entry == HOST_ENTRY_VAR && strcmp(current, group) == 0 && strcmp(e->name, name) == 0) return e->addr;
  }
  printf("no %s %s.%s\n", table == 'L' ? "log" : "param", group, name);
  exit(2);
}

static const char *log_type_name(int t) {
  static const char *names[] = {"?", "uint8_t", "uint16_t", "uint32_t", "int8_t", "int16_t", "int32_t", "float"};
  return t >= 1 && t <= 7 ? names[t] : "?";
}
static const char *param_type_name(int t) {
  switch (t & ~PARAM_RONLY) {
    case PARAM_UINT8: return "uint8_t";
    case PARAM_UINT16: return "uint16_t";
    case PARAM_FLOAT: return "float";
    default: return "?";
  }
}

static void dump_toc(void) {
  const char *current = "";
  for (const host_toc_entry_t *e = __start_host_toc; e < __stop_host_toc; ++e) {
    if (e->entry == HOST_ENTRY_GROUP_START) current = e->name;
    if (e->entry != HOST_ENTRY_VAR) continue;
    if (e->table == 'L') {
      printf("%s.%s log %s\n", current, e->name, log_type_name(e->type));
      continue;
    }
    printf("%s.%s %s %s ", current, e->name, (e->type & PARAM_RONLY) ? "param_ro" : "param",
           param_type_name(e->type));
    switch (e->type & ~PARAM_RONLY) {
      case PARAM_UINT8: printf("%u\n", *(const uint8_t *)e->addr); break;
      case PARAM_UINT16: printf("%u\n", *(const uint16_t *)e->addr); break;
      case PARAM_FLOAT: printf("%.9g\n", *(const float *)e->addr); break;
      default: printf("?\n"); break;
    }
  }
}

#define LOG_U8(g, n) (*(uint8_t *)toc_find('L', g, n))
#define LOG_I16(g, n) (*(int16_t *)toc_find('L', g, n))
#define LOG_U32(g, n) (*(uint32_t *)toc_find('L', g, n))
#define LOG_F(g, n) (*(float *)toc_find('L', g, n))
#define PARAM_U8(g, n) (*(uint8_t *)toc_find('P', g, n))

/* ---- the fake deck ---- */
typedef struct {
  cfdeck_parser_t parser;
  int silent;
  int requests;
  cfdeck_request_t last;
} fake_deck_t;
static fake_deck_t deck;

static void deck_serve(void) {
  uint8_t frame[CFDECK_MAX_FRAME_LEN];
  for (int i = 0; i < to_deck_len; ++i) {
    if (!cfdeck_parser_feed(&deck.parser, to_deck[i], frame)) continue;
    cfdeck_decode_request(frame, &deck.last);
    deck.requests++;
    if (deck.silent) continue;
    cfdeck_reply_t rep = {.seq = deck.last.seq, .status = CFDECK_STATUS_RUNNING};
    for (int a = 0; a < 3; ++a) {
      rep.terms[3 * a] = (int16_t)(1000 * (a + 1));
      rep.terms[3 * a + 1] = 50;
      rep.terms[3 * a + 2] = -5;
    }
    cfdeck_encode_reply(&rep, from_deck + from_deck_len);
    from_deck_len += CFDECK_REPLY_LEN;
  }
  to_deck_len = 0;
}

/* One 500 Hz period: the controller's hook, then the tasks, then the deck answers 0.8 ms later. */
static int16_t out[3];
static void period(float pid_roll, float pid_pitch, float pid_yaw, float thrust) {
  out[0] = (int16_t)pid_roll;
  out[1] = (int16_t)pid_pitch;
  out[2] = (int16_t)pid_yaw;
  snnRateHookApply(10.0f, -20.5f, 3.0f, 9.0f, -19.0f, 2.96f, thrust, &out[0], &out[1], &out[2]);
  CHECK(critical_depth == 0, "critical section left open by the hook");
  run_task("SNNTX");
  deck_serve();
  clock_us += 800;
  run_task("SNNRX");
  CHECK(critical_depth == 0, "critical section left open by the RX task");
  clock_us += 1200;
}

int main(int argc, char **argv) {
  if (argc > 1 && strcmp(argv[1], "--toc") == 0) {
    dump_toc();
    return 0;
  }
  cfdeck_parser_init(&deck.parser, CFDECK_TYPE_REQUEST);
  CHECK(host_deck_driver != NULL && strcmp(host_deck_driver->name, "bcTeensy") == 0, "driver name");
  CHECK(PARAM_U8("deck", "bcTeensy") == 0, "bcTeensy before init");
#ifdef CONFIG_DECK_SNN_TEENSY_UART2
  CHECK(host_deck_driver->usedPeriph == DECK_USING_UART2, "claims UART2");
#else
  CHECK(host_deck_driver->usedPeriph == DECK_USING_UART1, "claims UART1");
#endif
  host_deck_driver->init(NULL);
  CHECK(host_deck_driver->test(), "deck test after init");
  CHECK(host_deck_driver->status() == 0, "no fault after init");
  CHECK(PARAM_U8("deck", "bcTeensy") == 1, "bcTeensy after init");
  CHECK(uart_baud == CFDECK_BAUD_DEFAULT, "baud %u", uart_baud);
  CHECK(LOG_U8("snn_link", "status") == SNN_LINK_NO_DECK, "status starts 'no deck'");

  /* SNN off (the default): the PID's output passes, but the link is exercised. */
  deck.silent = 0;
  for (int i = 0; i < 20; ++i) period(111, 222, 333, 30000);
  CHECK(out[0] == 111 && out[1] == 222 && out[2] == 333, "SNN off: PID applied (%d %d %d)", out[0], out[1],
        out[2]);
  CHECK(LOG_U8("snn_link", "status") == SNN_LINK_OK, "link OK while off: %u", LOG_U8("snn_link", "status"));
  CHECK(deck.requests == 20, "requests sent %d", deck.requests);
  CHECK(deck.last.setpoint[1] == -205 && deck.last.measured[1] == -190 && deck.last.measured[2] == 30,
        "request carries the rate PID's inputs in 0.1 deg/s: %d %d %d", deck.last.setpoint[1],
        deck.last.measured[1], deck.last.measured[2]);
  CHECK(deck.last.flags == CFDECK_FLAG_ARMED, "armed flag");
  CHECK(*(uint16_t *)toc_find('L', "snn_link", "rtt") == 800, "rtt %u us",
        *(uint16_t *)toc_find('L', "snn_link", "rtt"));

  /* SNN on: roll and pitch from the deck (P + I + D), yaw from the PID. */
  PARAM_U8("snn_ctl", "enable") = 1;
  period(111, 222, 333, 30000);
  CHECK(out[0] == 1045 && out[1] == 2045 && out[2] == 333, "SNN on: applied %d %d %d", out[0], out[1], out[2]);
  CHECK(LOG_U8("snn_link", "active") == 3, "active %u", LOG_U8("snn_link", "active"));
  CHECK(LOG_F("snn_pid", "rollrate_p") == 1000.0f && LOG_F("snn_pid", "pitchrate_d") == -5.0f, "terms logged");
  CHECK(LOG_I16("pid_rate", "roll_output") == 111 && LOG_I16("pid_rate", "roll_output_snn") == 1045,
        "pid_rate outputs logged");
  CHECK(LOG_I16("snn_link", "tauRoll") == 1045 && LOG_I16("snn_link", "tauYaw") == 333, "applied logged");
  PARAM_U8("snn_ctl", "enYaw") = 1;
  period(111, 222, 333, 30000);
  CHECK(out[2] == 3045, "yaw enabled: %d", out[2]);
  PARAM_U8("snn_ctl", "enYaw") = 0;

  /* Silent deck: PID within two periods, and never a supervisor fault. */
  deck.silent = 1;
  period(111, 222, 333, 30000);
  CHECK(out[0] == 1045, "first silent period still uses the last reply");
  period(111, 222, 333, 30000);
  CHECK(out[0] == 111 && out[1] == 222, "second silent period: PID (%d %d)", out[0], out[1]);
  CHECK(LOG_U8("snn_link", "status") == SNN_LINK_TIMEOUT, "status timeout");
  for (int i = 0; i < 50; ++i) period(111, 222, 333, 30000);
  CHECK(host_deck_driver->status() == 0, "a silent deck must not be reported as a fault");
  CHECK(LOG_U32("snn_link", "timeouts") >= 50, "timeouts %u", LOG_U32("snn_link", "timeouts"));
  CHECK(LOG_U32("snn_link", "fallbacks") == 1, "fallbacks %u", LOG_U32("snn_link", "fallbacks"));

  /* Garbage on the line is counted and the link recovers after recoverN good replies. */
  deck.silent = 0;
  const uint8_t junk[] = {CFDECK_SYNC, 0x12, 0x34, CFDECK_SYNC, 0x12, 0x00, 0x99};
  memcpy(from_deck + from_deck_len, junk, sizeof(junk));
  from_deck_len += (int)sizeof(junk);
  int pid_periods = 0;
  for (int i = 0; i < 30; ++i) {
    period(111, 222, 333, 30000);
    pid_periods += out[0] == 111;
  }
  CHECK(pid_periods == 10, "periods on the PID after the deck returned: %d (1 + recoverN - 1)", pid_periods);
  CHECK(LOG_U32("snn_link", "badFrames") > 0, "garbage counted");

  /* Stream: 2 samples per 29-byte packet, consecutive indices. */
  PARAM_U8("snn_ctl", "stream") = 1;
  n_app_packets = 0;
  for (int i = 0; i < 20; ++i) period(111, 222, 333, i < 10 ? 30000 : 0);
  CHECK(n_app_packets == 10, "stream packets %d, want 10", n_app_packets);
  uint16_t first = 0;
  for (int i = 0; i < n_app_packets; ++i) {
    const uint8_t *p = app_packets[i];
    CHECK(app_packet_len[i] == (int)SNN_STREAM_PACKET_LEN && app_packet_len[i] <= APPCHANNEL_MTU, "len %d",
          app_packet_len[i]);
    CHECK(p[0] == ((SNN_STREAM_VERSION << 4) | 2u), "header %02x", p[0]);
    uint16_t index = (uint16_t)(p[1] | (p[2] << 8));
    if (i == 0) first = index;
    CHECK(index == (uint16_t)(first + 2 * i), "packet %d index %u", i, index);
    CHECK(cfdeck_get_i16(p + 3 + 1 + 2) == -205 && cfdeck_get_i16(p + 3 + 7 + 4) == 30, "sample values");
    uint8_t flags = p[3];
    CHECK((flags & SNN_STREAM_FLAG_ARMED) == (i < 5 ? 1 : 0), "armed flag of packet %d: %02x", i, flags);
  }
  app_channel_full = 1;
  for (int i = 0; i < 4; ++i) period(111, 222, 333, 30000);
  CHECK(LOG_U32("snn_link", "streamDrop") == 2, "stream drops %u", LOG_U32("snn_link", "streamDrop"));

  /* Failsafe task, every 20 ms: flying, the radio link lost for snn_safe.landMs (500 ms by default) ->
   * relax the priority, then land to 0 over max(z / 0.4, 1) s; once. */
  CHECK(*(uint16_t *)toc_find('P', "snn_safe", "landMs") == SNN_SAFE_DEFAULT_LAND_MS, "landMs at boot %u",
        *(uint16_t *)toc_find('P', "snn_safe", "landMs"));
  uint8_t *safe_state = (uint8_t *)toc_find('L', "snn_safe", "state");
  CHECK(*safe_state == SNN_SAFE_IDLE, "failsafe starts idle: %u", *safe_state);
  for (int i = 0; i < 50; ++i, clock_us += 20000) run_task("SNNSAFE");
  CHECK(*safe_state == SNN_SAFE_IDLE && land_calls == 0, "not flying: no action");
  /* A flight with no radio link at all (an on-board mission): never landed. */
  CHECK(*(uint8_t *)toc_find('P', "snn_safe", "arm") == 0, "snn_safe.arm at boot");
  radio_connected = 0;
  flying = 1;
  for (int i = 0; i < 500; ++i, clock_us += 20000) run_task("SNNSAFE");
  CHECK(*safe_state == SNN_SAFE_UNARMED && land_calls == 0, "no radio: unarmed (%u), lands %d", *safe_state,
        land_calls);
  flying = 0;
  run_task("SNNSAFE");
  radio_connected = 1;
  flying = 1;
  height_m = 0.8f;
  for (int i = 0; i < 50; ++i, clock_us += 20000) run_task("SNNSAFE");
  CHECK(*safe_state == SNN_SAFE_WATCHING && land_calls == 0, "flying, link up: watching (%u)", *safe_state);
  radio_connected = 0;
  int ticks_to_land = 0;
  while (land_calls == 0 && ticks_to_land < 100) {
    run_task("SNNSAFE");
    clock_us += 20000;
    ticks_to_land++;
  }
  CHECK(ticks_to_land == 26, "landed after %d ticks of 20 ms, want 26 (the first down tick + 500 ms)",
        ticks_to_land);
  CHECK(land_calls == 1 && relaxed_before_land, "land %d, priority relaxed first %d", land_calls,
        relaxed_before_land);
  CHECK(land_height == 0.0f && fabsf(land_duration - 2.0f) < 1e-6f, "land to %g over %g s",
        (double)land_height, (double)land_duration);
  CHECK(*safe_state == SNN_SAFE_LANDING, "state %u while landing", *safe_state);
  for (int i = 0; i < 100; ++i, clock_us += 20000) run_task("SNNSAFE");
  CHECK(land_calls == 1, "landed %d times", land_calls);
  flying = 0;
  run_task("SNNSAFE");
  CHECK(*safe_state == SNN_SAFE_LANDED_AFTER_LOSS, "state %u on the ground", *safe_state);
  /* landMs = 0 switches it off */
  *(uint16_t *)toc_find('P', "snn_safe", "landMs") = 0;
  flying = 1;
  for (int i = 0; i < 200; ++i, clock_us += 20000) run_task("SNNSAFE");
  CHECK(land_calls == 1 && *safe_state == SNN_SAFE_IDLE, "landMs 0: land %d state %u", land_calls,
        *safe_state);
  /* snn_safe.arm = 1: the ground station arms the flight; with the link down from take-off it lands. */
  *(uint16_t *)toc_find('P', "snn_safe", "landMs") = 500;
  *(uint8_t *)toc_find('P', "snn_safe", "arm") = 1;
  flying = 0;
  run_task("SNNSAFE");
  radio_connected = 0;
  flying = 1;
  for (int i = 0; i < 30; ++i, clock_us += 20000) run_task("SNNSAFE");
  CHECK(land_calls == 2, "armed explicitly, no link: land %d", land_calls);
  flying = 0;
  radio_connected = 1;

  /* Controller check: another controller in force -> snn_link.status 7 and snn_link.ctrl names it; the
   * PID back in force -> the hook's own status again. */
  CHECK(LOG_U8("snn_link", "ctrl") == ControllerTypePID, "ctrl %u under the PID", LOG_U8("snn_link", "ctrl"));
  controller_type = ControllerTypeMellinger;
  run_task("SNNSAFE");
  CHECK(LOG_U8("snn_link", "status") == SNN_LINK_NOT_PID && LOG_U8("snn_link", "ctrl") == ControllerTypeMellinger,
        "Mellinger: status %u ctrl %u", LOG_U8("snn_link", "status"), LOG_U8("snn_link", "ctrl"));
  CHECK(LOG_U8("snn_link", "active") == 0, "no active axis under Mellinger");
  controller_type = ControllerTypePID;
  run_task("SNNSAFE");
  for (int i = 0; i < 20; ++i) period(111, 222, 333, 30000);
  CHECK(LOG_U8("snn_link", "status") != SNN_LINK_NOT_PID && LOG_U8("snn_link", "ctrl") == ControllerTypePID,
        "PID again: status %u", LOG_U8("snn_link", "status"));

  printf("test_deck_driver: %d checks, %d failures\n", checks, failures);
  return failures ? 1 : 0;
}
