/*
 * host_fw.h: the host stand-ins for the firmware interfaces snn_teensy_deck.c uses (FreeRTOS queues,
 * tasks and critical sections, the UART drivers, the app channel, the deck, log and param registration,
 * the microsecond clock, the radio link, commander, high-level commander and supervisor calls of the
 * link-loss failsafe, reading a log variable). The test harness (host/test_deck_driver.c) owns the state
 * they act on.
 *
 * Task loops are infinite in the firmware; here a blocking receive with nothing to deliver longjmps back
 * to the harness (host_run_task), so the harness runs each task until it would block.
 */
#ifndef HOST_FW_H
#define HOST_FW_H

#include <setjmp.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

/* FreeRTOS */
typedef long BaseType_t;
typedef unsigned long UBaseType_t;
typedef uint32_t TickType_t;
typedef uint32_t StackType_t;
typedef struct host_queue host_queue_t;
typedef host_queue_t *xQueueHandle;
typedef host_queue_t *QueueHandle_t;
#define pdTRUE 1
#define pdFALSE 0
#define portMAX_DELAY 0xFFFFFFFFu
#define configMINIMAL_STACK_SIZE 150
#define M2T(X) ((unsigned int)(X))

BaseType_t xQueueSend(xQueueHandle q, const void *item, TickType_t ticks);
BaseType_t xQueueReceive(xQueueHandle q, void *item, TickType_t ticks);
void host_enter_critical(void);
void host_exit_critical(void);
#define taskENTER_CRITICAL() host_enter_critical()
void vTaskDelay(TickType_t ticks); /* the task would block: back to the harness */
#define taskEXIT_CRITICAL() host_exit_critical()

/* FreeRTOS static allocation (task.h, queue.h), with the real signatures; the harness records the tasks
 * and gives the queue its own storage. */
typedef struct { uint8_t opaque[96]; } StaticTask_t;
typedef struct { uint8_t opaque[80]; } StaticQueue_t;
typedef void (*TaskFunction_t)(void *);
typedef struct host_task *TaskHandle_t;
TaskHandle_t xTaskCreateStatic(TaskFunction_t pxTaskCode, const char *const pcName, const uint32_t ulStackDepth,
                               void *const pvParameters, UBaseType_t uxPriority, StackType_t *const puxStackBuffer,
                               StaticTask_t *const pxTaskBuffer);
QueueHandle_t xQueueCreateStatic(UBaseType_t uxQueueLength, UBaseType_t uxItemSize, uint8_t *pucQueueStorage,
                                 StaticQueue_t *pxQueueBuffer);

/* usec_time.h */
uint64_t usecTimestamp(void);

/* debug.h */
#define DEBUG_PRINT(fmt, ...) host_debug_print(fmt, ##__VA_ARGS__)
void host_debug_print(const char *fmt, ...);

/* uart1.h / uart2.h: one fake UART, whichever the driver picks */
void uart1Init(uint32_t baudrate);
void uart1SendDmaIfAvailable(uint32_t size, uint8_t *data);
bool uart1GetDataWithTimeout(uint8_t *c, uint32_t timeoutTicks);
void uart2Init(uint32_t baudrate);
void uart2SendData(uint32_t size, uint8_t *data);
bool uart2GetCharWithTimeout(uint8_t *c, uint32_t timeoutTicks);

/* controller.h (crazyflie-firmware 2026.08, without CONFIG_CONTROLLER_OOT) */
typedef enum {
  ControllerTypeAutoSelect,
  ControllerTypePID,
  ControllerTypeMellinger,
  ControllerTypeINDI,
  ControllerTypeBrescianini,
  ControllerTypeLee,
  ControllerType_COUNT,
} ControllerType;
ControllerType controllerGetType(void);

/* crtp.h, commander.h, crtp_commander_high_level.h, supervisor.h */
bool crtpIsConnected(void);
void commanderRelaxPriority(void);
int crtpCommanderHighLevelLand(const float absoluteHeight_m, const float duration_s);
bool supervisorIsFlying(void);

/* log.h: reading a variable by name */
typedef uint16_t logVarId_t;
logVarId_t logGetVarId(const char *group, const char *name);
float logGetFloat(logVarId_t varid);
static inline bool logVarIdIsValid(logVarId_t varId) { return varId != 0xFFFFu; }

/* app_channel.h */
#define APPCHANNEL_MTU 30
int appchannelSendDataPacket(void *data, size_t length);

/* deck.h */
typedef struct deckInfo_s {
  int unused;
} DeckInfo;
#define DECK_USING_UART1 0x0C00u
#define DECK_USING_UART2 0x0003u
typedef struct deck_driver {
  const char *name;
  uint32_t usedPeriph;
  void (*init)(DeckInfo *);
  bool (*test)(void);
  uint8_t (*status)(void);
} DeckDriver;
extern const DeckDriver *host_deck_driver;
#define DECK_DRIVER(NAME) const DeckDriver *host_deck_driver = &(NAME)

/* log.h / param.h: entries in a section, walked by the harness like the firmware walks its TOC.
 * Built with -fno-toplevel-reorder so entries keep their source order (group start, vars, stop). */
#define HOST_ENTRY_GROUP_START 1
#define HOST_ENTRY_GROUP_STOP 2
#define HOST_ENTRY_VAR 3
typedef struct {
  uint8_t table; /* 'L' log, 'P' param */
  uint8_t entry;
  int type;
  const char *name;
  void *addr;
} host_toc_entry_t;
#define HOST_CAT2(a, b) a##b
#define HOST_CAT(a, b) HOST_CAT2(a, b)
#define HOST_TOC(TABLE, ENTRY, TYPE, NAME, ADDR)                                                   \
  static const host_toc_entry_t HOST_CAT(host_toc_, __LINE__)                                      \
      __attribute__((section("host_toc"), used, aligned(sizeof(void *)))) = {TABLE, ENTRY, TYPE, NAME, \
                                                                              (void *)(ADDR)}

#define LOG_UINT8 1
#define LOG_UINT16 2
#define LOG_UINT32 3
#define LOG_INT8 4
#define LOG_INT16 5
#define LOG_INT32 6
#define LOG_FLOAT 7
#define LOG_GROUP_START(NAME) HOST_TOC('L', HOST_ENTRY_GROUP_START, 0, #NAME, 0);
#define LOG_GROUP_STOP(NAME) HOST_TOC('L', HOST_ENTRY_GROUP_STOP, 0, #NAME, 0);
#define LOG_ADD(TYPE, NAME, ADDRESS) HOST_TOC('L', HOST_ENTRY_VAR, TYPE, #NAME, ADDRESS);

#define PARAM_UINT8 0x08
#define PARAM_UINT16 0x09
#define PARAM_FLOAT 0x06
#define PARAM_RONLY 0x40
#define PARAM_GROUP_START(NAME) HOST_TOC('P', HOST_ENTRY_GROUP_START, 0, #NAME, 0);
#define PARAM_GROUP_STOP(NAME) HOST_TOC('P', HOST_ENTRY_GROUP_STOP, 0, #NAME, 0);
#define PARAM_ADD(TYPE, NAME, ADDRESS) HOST_TOC('P', HOST_ENTRY_VAR, TYPE, #NAME, ADDRESS);
#define PARAM_ADD_CORE(TYPE, NAME, ADDRESS) HOST_TOC('P', HOST_ENTRY_VAR, TYPE, #NAME, ADDRESS);

#endif /* HOST_FW_H */
