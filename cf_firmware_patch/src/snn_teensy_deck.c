/*
 * snn_teensy_deck.c: driver of the SNN rate-controller deck (a Teensy 4.0 on UART1 or UART2, no ID memory,
 * so forced on by CONFIG_DECK_FORCE="bcTeensy"), and the rate-loop hook that lets its torques drive the
 * mixer.
 *
 * Data path, per 500 Hz attitude period n (stabilizer task, never waits on the UART):
 *   controller_pid.c runs the stock rate PID, then calls snnRateHookApply(), which
 *   1. queues request n (rate setpoints, measured rates, armed flag; cf_deck_uart.h) for the TX task,
 *   2. tells snn_link the request went out and asks it which torques to apply (snn_link.h has the rules),
 *   3. appends the period's sample to the app-channel stream when snn_ctl.stream is on (snn_stream.h).
 * The TX task writes queued frames to the UART and stream packets to the app channel. The RX task feeds
 * UART bytes to the shared parser and hands each valid reply, time-stamped, to snn_link. snn_link is
 * shared by the stabilizer and RX tasks; every access runs inside a (short) critical section.
 *
 * Link-loss failsafe (snn_failsafe.h has the rule): a small task, independent of the deck, ticks every
 * 20 ms with crtpIsConnected(), supervisorIsFlying() and stateEstimate.z; when the radio link has been
 * lost in flight for snn_safe.landMs it relaxes the commander's priority and commands a high-level land
 * (the stock firmware has no watchdog for flights under the high-level commander). It lands only flights
 * that are armed: by the radio link up while flying, or by the ground station (snn_safe.arm = 1).
 *
 * Controller check: the same task reads controllerGetType(); when the controller in force (after
 * auto-select) is not the PID, whose rate loop carries the hook, snn_link.status reads 7 ("not PID") and
 * snn_link.ctrl names the controller, so the ground station can refuse an SNN flight that would not be one.
 *
 * Memory: the tasks' stacks and control blocks and the TX queue are in normal RAM, not in CCM (the
 * stock image leaves less than 1 KB of its 64 KB CCM free).
 *
 * Supervisor: the deck's status probe reports a fault (non-zero) only when the driver failed to
 * initialise (UART, queue or tasks). A silent, slow, garbled or late deck is handled by falling back to
 * the PID and is never reported as a fault, since a fault would make the supervisor cut the motors.
 */
#define DEBUG_MODULE "SNNDECK"

#include <stdbool.h>
#include <stdint.h>
#include <string.h>

#include "FreeRTOS.h"
#include "queue.h"
#include "task.h"

#include "app_channel.h"
#include "commander.h"
#include "controller.h"
#include "crtp.h"
#include "crtp_commander_high_level.h"
#include "debug.h"
#include "deck.h"
#include "log.h"
#include "param.h"
#include "supervisor.h"
#include "usec_time.h"

#include "cf_deck_uart.h"
#include "snn_failsafe.h"
#include "snn_link.h"
#include "snn_rate_hook.h"
#include "snn_stream.h"

/* Kconfig symbols are visible only through this header (the build does not force-include it). */
#include "autoconf.h"
#if !defined(CONFIG_DECK_SNN_TEENSY) || !defined(CONFIG_DECK_SNN_TEENSY_BAUDRATE)
#error "snn_teensy_deck.c needs CONFIG_DECK_SNN_TEENSY and CONFIG_DECK_SNN_TEENSY_BAUDRATE from autoconf.h"
#endif

#if defined(CONFIG_DECK_SNN_TEENSY_UART2)
#include "uart2.h"
#define SNN_UART_INIT(baud) uart2Init(baud)
#define SNN_UART_SEND(len, data) uart2SendData((len), (data))
#define SNN_UART_GET(byte, ticks) uart2GetCharWithTimeout((byte), (ticks))
#define SNN_UART_PERIPH DECK_USING_UART2
#else
#include "uart1.h"
#define SNN_UART_INIT(baud) uart1Init(baud)
#define SNN_UART_SEND(len, data) uart1SendDmaIfAvailable((len), (data))
#define SNN_UART_GET(byte, ticks) uart1GetDataWithTimeout((byte), (ticks))
#define SNN_UART_PERIPH DECK_USING_UART1
#endif

/* snn_link.h restates the two deck status bits it reads; they must be the protocol's. */
typedef char snn_status_bits_match_protocol[(SNN_LINK_DECK_RUNNING == CFDECK_STATUS_RUNNING &&
                                             SNN_LINK_DECK_BYPASS == CFDECK_STATUS_BYPASS)
                                                ? 1
                                                : -1];

/* Just below the stabilizer, so a queued request leaves within the period it was made in. */
#define SNN_TX_TASK_PRI 4
#define SNN_RX_TASK_PRI 3
#define SNN_TASK_STACKSIZE (2 * configMINIMAL_STACK_SIZE)
#define SNN_TX_QUEUE_LEN 6
/* The failsafe: its 20 ms tick needs no precision; the high-level land it calls plans a trajectory. */
#define SNN_SAFE_TASK_PRI 2
#define SNN_SAFE_TASK_STACKSIZE (3 * configMINIMAL_STACK_SIZE)
#define SNN_SAFE_PERIOD_MS 20

typedef enum { SNN_JOB_UART = 0, SNN_JOB_STREAM = 1 } snn_job_kind_t;

typedef struct {
  uint8_t kind; /* snn_job_kind_t */
  uint8_t len;
  uint8_t data[SNN_STREAM_PACKET_LEN > CFDECK_REQUEST_LEN ? SNN_STREAM_PACKET_LEN : CFDECK_REQUEST_LEN];
} snn_job_t;

static bool isInit = false;
static snn_link_t link;
static cfdeck_parser_t parser;
static snn_stream_packer_t packer;
static uint8_t requestSeq;
static uint16_t sampleIndex;
/* Outside the tasks' stacks: the UART1 DMA cannot read CCM RAM, where static task stacks may live. */
static uint8_t txDmaBuffer[sizeof(((snn_job_t *)0)->data)];

/* Static task and queue memory in .bss (normal RAM), not static_mem.h's CCM sections. */
static uint8_t txQueueStorage[SNN_TX_QUEUE_LEN * sizeof(snn_job_t)];
static StaticQueue_t txQueueBuffer;
static xQueueHandle txQueue;
static StackType_t txTaskStack[SNN_TASK_STACKSIZE];
static StaticTask_t txTaskBuffer;
static StackType_t rxTaskStack[SNN_TASK_STACKSIZE];
static StaticTask_t rxTaskBuffer;
static StackType_t safeTaskStack[SNN_SAFE_TASK_STACKSIZE];
static StaticTask_t safeTaskBuffer;

/* The link-loss failsafe: its state (only the failsafe task writes it), parameter and height source. */
static snn_safe_t safe;
static bool safeTaskStarted = false;
static uint16_t paramLandMs = SNN_SAFE_DEFAULT_LAND_MS;
static uint8_t paramSafeArm = 0;
static uint8_t controllerInForce; /* controllerGetType(), for snn_link.ctrl */
static logVarId_t heightVarId;
static bool heightVarLooked = false;

/* Parameters (snn_ctl.*), read into the link's configuration every period. */
static uint8_t paramEnable = 0;
static uint8_t paramEnRoll = 1;
static uint8_t paramEnPitch = 1;
static uint8_t paramEnYaw = 0;
static float paramGain = 1.0f;
static float paramTorqueMax = 32767.0f;
static uint16_t paramRecoverN = 10;
static float paramTrackErrMax = 0.0f;
static uint16_t paramTrackErrN = 25;
static uint8_t paramStream = 0;

/* Log mirrors that are not fields of the link. */
static int16_t pidRollOut, pidPitchOut, pidYawOut;
static int16_t snnRollOut, snnPitchOut, snnYawOut;
static int16_t appliedRoll, appliedPitch, appliedYaw;
static uint16_t rttLog;
static uint32_t txDropped;
static uint32_t streamDropped;
static uint32_t parserBadReported; /* parser errors already passed to the link */

static int16_t snnSaturate(float v) {
  /* As the stock rate PID: +-INT16_MAX, so a later negation cannot overflow. */
  if (!(v == v)) return 0;
  if (v > (float)INT16_MAX) return INT16_MAX;
  if (v < -(float)INT16_MAX) return -INT16_MAX;
  return (int16_t)v;
}

static void snnReadParams(snn_link_config_t *cfg) {
  cfg->enable = paramEnable;
  cfg->axis_mask = (uint8_t)((paramEnRoll ? SNN_AXIS_ROLL : 0u) | (paramEnPitch ? SNN_AXIS_PITCH : 0u) |
                             (paramEnYaw ? SNN_AXIS_YAW : 0u));
  cfg->gain = paramGain;
  cfg->torque_limit = paramTorqueMax;
  cfg->recover_after = paramRecoverN;
  cfg->track_err_max = paramTrackErrMax;
  cfg->track_err_periods = paramTrackErrN;
}

static void snnTxTask(void *arg) {
  snn_job_t job;
  for (;;) {
    if (xQueueReceive(txQueue, &job, portMAX_DELAY) != pdTRUE) continue;
    if (job.kind == SNN_JOB_UART) {
      memcpy(txDmaBuffer, job.data, job.len);
      SNN_UART_SEND(job.len, txDmaBuffer);
    } else if (appchannelSendDataPacket(job.data, job.len) != pdTRUE) {
      streamDropped++;
    }
  }
}

static void snnRxTask(void *arg) {
  uint8_t byte;
  uint8_t frame[CFDECK_MAX_FRAME_LEN];
  for (;;) {
    if (!SNN_UART_GET(&byte, portMAX_DELAY)) continue;
    int complete = cfdeck_parser_feed(&parser, byte, frame);
    uint32_t bad = parser.crc_errors + parser.header_errors;
    if (!complete && bad == parserBadReported) continue;
    uint64_t now = usecTimestamp();
    snn_reply_t reply = {0};
    if (complete) {
      cfdeck_reply_t wire;
      cfdeck_decode_reply(frame, &wire);
      reply.seq = wire.seq;
      reply.status = wire.status;
      for (int i = 0; i < SNN_LINK_TERMS; ++i) reply.terms[i] = (float)wire.terms[i];
    }
    taskENTER_CRITICAL();
    if (bad != parserBadReported) snn_link_on_bad_frames(&link, bad - parserBadReported);
    if (complete) snn_link_on_reply(&link, &reply, now);
    taskEXIT_CRITICAL();
    parserBadReported = bad;
  }
}

/* One failsafe tick; the land goes through the public commander API as a ground station's would. */
static void snnSafeTick(void) {
  if (!heightVarLooked) {
    heightVarId = logGetVarId("stateEstimate", "z");
    heightVarLooked = true;
  }
  /* Without a height estimate the landing takes the minimum time (snn_safe_land_duration). */
  const float z = logVarIdIsValid(heightVarId) ? logGetFloat(heightVarId) : 0.0f;
  const uint16_t landMs = paramLandMs;
  snn_safe_action_t action = snn_safe_step(&safe, landMs, paramSafeArm ? 1u : 0u, usecTimestamp(),
                                           crtpIsConnected() ? 1u : 0u, supervisorIsFlying() ? 1u : 0u, z);
  if (!action.land) return;
  /* Relaxing the priority first hands the setpoint slot to the high-level commander, whoever flew. */
  commanderRelaxPriority();
  const int refused = crtpCommanderHighLevelLand(0.0f, action.duration_s);
  /* Printed values stay in int range (a NaN height fails both comparisons and prints as 0). */
  const int zCm = (z > -1.0e6f && z < 1.0e6f) ? (int)(z * 100.0f) : 0;
  const int durationMs = action.duration_s < 1.0e6f ? (int)(action.duration_s * 1000.0f) : -1;
  DEBUG_PRINT("radio link lost in flight: failsafe landing from %d cm over %d ms (landMs %u, error %d)\n",
              zCm, durationMs, (unsigned)landMs, refused);
}

/* The SNN lives in the PID controller's rate loop: with another controller in force it never drives. */
static void snnControllerCheck(void) {
  const ControllerType type = controllerGetType();
  controllerInForce = (uint8_t)type;
  taskENTER_CRITICAL();
  snn_link_note_controller(&link, type == ControllerTypePID ? 1u : 0u);
  taskEXIT_CRITICAL();
}

static void snnSafeTask(void *arg) {
  for (;;) {
    snnSafeTick();
    snnControllerCheck();
    vTaskDelay(M2T(SNN_SAFE_PERIOD_MS));
  }
}

void snnRateHookApply(float rollRateDesired, float pitchRateDesired, float yawRateDesired,
                      float rollRateActual, float pitchRateActual, float yawRateActual, float thrust,
                      int16_t *roll, int16_t *pitch, int16_t *yaw) {
  if (!isInit) return;
  const float setpoint[3] = {rollRateDesired, pitchRateDesired, yawRateDesired};
  const float measured[3] = {rollRateActual, pitchRateActual, yawRateActual};
  const uint8_t armed = thrust > 0.0f;
  uint64_t now = usecTimestamp();

  cfdeck_request_t request;
  request.seq = ++requestSeq;
  request.flags = armed ? CFDECK_FLAG_ARMED : 0u;
  for (int i = 0; i < 3; ++i) {
    request.setpoint[i] = cfdeck_rate_to_wire(setpoint[i]);
    request.measured[i] = cfdeck_rate_to_wire(measured[i]);
  }
  snn_job_t job = {.kind = SNN_JOB_UART, .len = CFDECK_REQUEST_LEN};
  cfdeck_encode_request(&request, job.data);
  bool queued = xQueueSend(txQueue, &job, 0) == pdTRUE;
  if (!queued) txDropped++;

  pidRollOut = *roll;
  pidPitchOut = *pitch;
  pidYawOut = *yaw;
  const float pid[3] = {(float)*roll, (float)*pitch, (float)*yaw};
  const float error[3] = {setpoint[0] - measured[0], setpoint[1] - measured[1], setpoint[2] - measured[2]};
  float applied[3];
  snn_link_config_t cfg = link.cfg;
  snnReadParams(&cfg);

  taskENTER_CRITICAL();
  link.cfg = cfg;
  /* A request that never left is not waited for: the previous one stays current. */
  if (queued) snn_link_on_request_sent(&link, request.seq, now);
  uint8_t active = snn_link_select(&link, pid, error, armed, now, applied);
  rttLog = link.rtt_us > 0xFFFFu ? 0xFFFFu : (uint16_t)link.rtt_us;
  snnRollOut = snnSaturate(link.snn_torque[0]);
  snnPitchOut = snnSaturate(link.snn_torque[1]);
  snnYawOut = snnSaturate(link.snn_torque[2]);
  taskEXIT_CRITICAL();

  *roll = appliedRoll = snnSaturate(applied[0]);
  *pitch = appliedPitch = snnSaturate(applied[1]);
  *yaw = appliedYaw = snnSaturate(applied[2]);

  uint16_t index = sampleIndex++;
  if (paramStream) {
    snn_stream_sample_t sample;
    snn_stream_make_sample(&sample, setpoint, measured, armed, active);
    snn_job_t packet = {.kind = SNN_JOB_STREAM, .len = SNN_STREAM_PACKET_LEN};
    if (snn_stream_push(&packer, index, &sample, packet.data) && xQueueSend(txQueue, &packet, 0) != pdTRUE) {
      streamDropped++;
    }
  }
}

static void snnDeckInit(DeckInfo *info) {
  if (!safeTaskStarted) { /* the failsafe does not need the deck: it runs even if the UART side fails */
    snn_safe_init(&safe);
    xTaskCreateStatic(snnSafeTask, "SNNSAFE", SNN_SAFE_TASK_STACKSIZE, NULL, SNN_SAFE_TASK_PRI, safeTaskStack,
                      &safeTaskBuffer);
    safeTaskStarted = true;
  }
  if (isInit) return;
  snn_link_config_t cfg;
  snn_link_default_config(&cfg);
  snnReadParams(&cfg);
  snn_link_init(&link, &cfg);
  cfdeck_parser_init(&parser, CFDECK_TYPE_REPLY);
  snn_stream_init(&packer);

  SNN_UART_INIT(CONFIG_DECK_SNN_TEENSY_BAUDRATE);
  txQueue = xQueueCreateStatic(SNN_TX_QUEUE_LEN, sizeof(snn_job_t), txQueueStorage, &txQueueBuffer);
  if (txQueue == NULL) {
    DEBUG_PRINT("no TX queue: SNN deck disabled, the PID flies\n");
    return;
  }
  xTaskCreateStatic(snnTxTask, "SNNTX", SNN_TASK_STACKSIZE, NULL, SNN_TX_TASK_PRI, txTaskStack, &txTaskBuffer);
  xTaskCreateStatic(snnRxTask, "SNNRX", SNN_TASK_STACKSIZE, NULL, SNN_RX_TASK_PRI, rxTaskStack, &rxTaskBuffer);
  DEBUG_PRINT("SNN deck on UART%d at %d baud\n", (SNN_UART_PERIPH == DECK_USING_UART2) ? 2 : 1,
              (int)CONFIG_DECK_SNN_TEENSY_BAUDRATE);
  isInit = true;
}

static bool snnDeckTest(void) { return isInit; }

/* Non-zero only when init failed: a slow or silent deck is a PID fallback, never a motor cut. */
static uint8_t snnDeckStatus(void) { return isInit ? 0 : 1; }

static const DeckDriver snnTeensyDriver = {
    .name = "bcTeensy",
    .usedPeriph = SNN_UART_PERIPH,
    .init = snnDeckInit,
    .test = snnDeckTest,
    .status = snnDeckStatus,
};

DECK_DRIVER(snnTeensyDriver);

PARAM_GROUP_START(deck)
/**
 * @brief Nonzero if the SNN (Teensy) deck driver is running (forced: the deck has no ID memory)
 */
PARAM_ADD_CORE(PARAM_UINT8 | PARAM_RONLY, bcTeensy, &isInit)
PARAM_GROUP_STOP(deck)

PARAM_GROUP_START(snn_ctl)
/**
 * @brief Master switch: 1 lets the SNN drive the enabled axes, 0 keeps the stock rate PID
 */
PARAM_ADD(PARAM_UINT8, enable, &paramEnable)
/**
 * @brief SNN drives roll when enabled (1)
 */
PARAM_ADD(PARAM_UINT8, enRoll, &paramEnRoll)
/**
 * @brief SNN drives pitch when enabled (1)
 */
PARAM_ADD(PARAM_UINT8, enPitch, &paramEnPitch)
/**
 * @brief SNN drives yaw when enabled (0: yaw stays on the PID)
 */
PARAM_ADD(PARAM_UINT8, enYaw, &paramEnYaw)
/**
 * @brief Gain applied to the deck's P + I + D
 */
PARAM_ADD(PARAM_FLOAT, gain, &paramGain)
/**
 * @brief A deck torque beyond +-torqueMax (rate-PID units) rejects the reply
 */
PARAM_ADD(PARAM_FLOAT, torqueMax, &paramTorqueMax)
/**
 * @brief Consecutive good replies before the SNN drives again after a fallback
 */
PARAM_ADD(PARAM_UINT16, recoverN, &paramRecoverN)
/**
 * @brief Rate tracking error (deg/s) that trips the fallback; 0 disables the monitor
 */
PARAM_ADD(PARAM_FLOAT, trackErrMax, &paramTrackErrMax)
/**
 * @brief Periods above trackErrMax that trip the fallback
 */
PARAM_ADD(PARAM_UINT16, trackErrN, &paramTrackErrN)
/**
 * @brief 1 streams setpoints and rates at 500 Hz on the app channel (docs/appchannel-stream.md)
 */
PARAM_ADD(PARAM_UINT8, stream, &paramStream)
PARAM_GROUP_STOP(snn_ctl)

LOG_GROUP_START(snn_pid)
/**
 * @brief Deck's roll-rate P term (rate-PID units), 0 when no fresh reply
 */
LOG_ADD(LOG_FLOAT, rollrate_p, &link.terms[0])
/**
 * @brief Deck's roll-rate I term
 */
LOG_ADD(LOG_FLOAT, rollrate_i, &link.terms[1])
/**
 * @brief Deck's roll-rate D term
 */
LOG_ADD(LOG_FLOAT, rollrate_d, &link.terms[2])
/**
 * @brief Deck's pitch-rate P term
 */
LOG_ADD(LOG_FLOAT, pitchrate_p, &link.terms[3])
/**
 * @brief Deck's pitch-rate I term
 */
LOG_ADD(LOG_FLOAT, pitchrate_i, &link.terms[4])
/**
 * @brief Deck's pitch-rate D term
 */
LOG_ADD(LOG_FLOAT, pitchrate_d, &link.terms[5])
/**
 * @brief Deck's yaw-rate P term
 */
LOG_ADD(LOG_FLOAT, yawrate_p, &link.terms[6])
/**
 * @brief Deck's yaw-rate I term
 */
LOG_ADD(LOG_FLOAT, yawrate_i, &link.terms[7])
/**
 * @brief Deck's yaw-rate D term
 */
LOG_ADD(LOG_FLOAT, yawrate_d, &link.terms[8])
/**
 * @brief Status byte of the deck's newest reply (CFDECK_STATUS_* bits)
 */
LOG_ADD(LOG_UINT8, status, &link.deck_status)
LOG_GROUP_STOP(snn_pid)

LOG_GROUP_START(pid_rate)
/**
 * @brief Stock rate PID roll output (before the SNN override)
 */
LOG_ADD(LOG_INT16, roll_output, &pidRollOut)
/**
 * @brief SNN roll torque: gain * (P + I + D), saturated to int16
 */
LOG_ADD(LOG_INT16, roll_output_snn, &snnRollOut)
/**
 * @brief Stock rate PID pitch output (before the SNN override)
 */
LOG_ADD(LOG_INT16, pitch_output, &pidPitchOut)
/**
 * @brief SNN pitch torque
 */
LOG_ADD(LOG_INT16, pitch_output_snn, &snnPitchOut)
/**
 * @brief Stock rate PID yaw output (before the SNN override and the controller's yaw negation)
 */
LOG_ADD(LOG_INT16, yaw_output, &pidYawOut)
/**
 * @brief SNN yaw torque
 */
LOG_ADD(LOG_INT16, yaw_output_snn, &snnYawOut)
LOG_GROUP_STOP(pid_rate)

LOG_GROUP_START(snn_link)
/**
 * @brief Axes the SNN drove this period: bit 0 roll, bit 1 pitch, bit 2 yaw (0: all PID)
 */
LOG_ADD(LOG_UINT8, active, &link.active_mask)
/**
 * @brief Link status: 0 no deck, 1 OK, 2 timeout, 3 recovering, 4 bad data, 5 deck idle, 6 tracking trip,
 * 7 not PID (the controller in force is not the PID: the SNN cannot drive)
 */
LOG_ADD(LOG_UINT8, status, &link.status)
/**
 * @brief Roll torque applied to the mixer (rate-PID units, before the yaw negation)
 */
LOG_ADD(LOG_INT16, tauRoll, &appliedRoll)
/**
 * @brief Pitch torque applied to the mixer
 */
LOG_ADD(LOG_INT16, tauPitch, &appliedPitch)
/**
 * @brief Yaw torque applied to the mixer (before the controller's yaw negation)
 */
LOG_ADD(LOG_INT16, tauYaw, &appliedYaw)
/**
 * @brief Round-trip time of the newest accepted reply (us, saturates at 65535)
 */
LOG_ADD(LOG_UINT16, rtt, &rttLog)
/**
 * @brief Frames rejected by the parser (CRC or header errors)
 */
LOG_ADD(LOG_UINT32, badFrames, &link.bad_frames)
/**
 * @brief Requests left unanswered within two periods (counted once the deck has answered)
 */
LOG_ADD(LOG_UINT32, timeouts, &link.timeouts)
/**
 * @brief Replies dropped as stale: they answer an older request (a late deck)
 */
LOG_ADD(LOG_UINT32, stale, &link.stale_replies)
/**
 * @brief Replies dropped as duplicates of an answered request
 */
LOG_ADD(LOG_UINT32, dup, &link.duplicate_replies)
/**
 * @brief Periods whose fresh reply was rejected (not finite or beyond torqueMax)
 */
LOG_ADD(LOG_UINT32, rejected, &link.rejected)
/**
 * @brief Transitions from SNN authority back to the PID
 */
LOG_ADD(LOG_UINT32, fallbacks, &link.fallbacks)
/**
 * @brief Requests not queued for the UART (TX queue full)
 */
LOG_ADD(LOG_UINT32, txDrop, &txDropped)
/**
 * @brief App-channel stream packets dropped (queue or radio buffer full)
 */
LOG_ADD(LOG_UINT32, streamDrop, &streamDropped)
/**
 * @brief Controller in force after auto-select (controllerGetType(): 1 PID, 2 Mellinger, 3 INDI,
 * 4 Brescianini, 5 Lee, 6 out-of-tree); the SNN drives only under 1
 */
LOG_ADD(LOG_UINT8, ctrl, &controllerInForce)
LOG_GROUP_STOP(snn_link)

PARAM_GROUP_START(snn_safe)
/**
 * @brief Radio link lost in flight for this long (ms, after crtpIsConnected() turns false) lands; 0: off
 */
PARAM_ADD(PARAM_UINT16, landMs, &paramLandMs)
/**
 * @brief 1: arm the link-loss failsafe for every flight (the ground station's explicit arming); 0: a flight
 * is armed only once it has had the radio link up while flying, so a flight with no radio is never landed
 */
PARAM_ADD(PARAM_UINT8, arm, &paramSafeArm)
PARAM_GROUP_STOP(snn_safe)

LOG_GROUP_START(snn_safe)
/**
 * @brief Link-loss failsafe: 0 idle, 1 watching the link in flight, 2 landing, 3 landed after a loss,
 * 4 flying unarmed (no radio link in this flight yet, arm 0)
 */
LOG_ADD(LOG_UINT8, state, &safe.state)
LOG_GROUP_STOP(snn_safe)
