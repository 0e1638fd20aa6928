/* host stand-in for the generated Kconfig header: the patch's symbols as snn_teensy_defconfig sets them;
 * -DCONFIG_DECK_SNN_TEENSY_UART2 selects the other UART. */
#define CONFIG_DECK_SNN_TEENSY 1
#define CONFIG_DECK_SNN_TEENSY_BAUDRATE 460800
#ifndef CONFIG_DECK_SNN_TEENSY_UART2
#define CONFIG_DECK_SNN_TEENSY_UART1 1
#endif
