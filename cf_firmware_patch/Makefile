# Host builds and tests of the Crazyflie firmware patch (the firmware build itself happens in a
# crazyflie-firmware checkout, see README.md).
#
#   make host     build/libsnnlink.so: the state machine for the simulator (crazyflie_sim/patch_c/link_state.py)
#                 build/libsnnfailsafe.so: the link-loss landing rule (crazyflie_sim/patch_c/failsafe.py)
#   make test     compile and run the C tests (state machine fault injection; the failsafe rule; the driver
#                 on stand-ins)
#   make patch    regenerate crazyflie-firmware-2026.08.patch from src/, firmware_hunks/ and the protocol
#   make check-patch            fail if the patch is out of date
#   make apply-check CF_FIRMWARE_DIR=/path/to/crazyflie-firmware    git apply --check in that checkout

CC ?= gcc
PYTHON ?= $(shell test -x ../.venv/bin/python && echo ../.venv/bin/python || echo python3)
BUILD := build
PROTOCOL := ../deck_firmware/protocol
CFLAGS_COMMON := -std=c99 -Wall -Wextra -Werror -O2 -I src -I $(PROTOCOL)
# The driver on stand-ins: gnu99 for the section start/stop symbols, source order kept for the TOC walk.
CFLAGS_DRIVER := -std=gnu99 -Wall -Wextra -Werror -Wno-unused-parameter -Wno-clobbered -O1 \
                 -fno-toplevel-reorder -I host/fw_standins -I src -I $(PROTOCOL)

LINK_SRC := src/snn_link.c src/snn_link.h
SAFE_SRC := src/snn_failsafe.c src/snn_failsafe.h
DRIVER_SRC := src/snn_teensy_deck.c src/snn_stream.h src/snn_rate_hook.h $(PROTOCOL)/cf_deck_uart.h \
              $(wildcard host/fw_standins/*.h)

.PHONY: all host test patch check-patch apply-check clean

all: host

host: $(BUILD)/libsnnlink.so $(BUILD)/libsnnfailsafe.so

$(BUILD):
	mkdir -p $(BUILD)

$(BUILD)/libsnnlink.so: $(LINK_SRC) | $(BUILD)
	$(CC) $(CFLAGS_COMMON) -fPIC -shared src/snn_link.c -o $@

$(BUILD)/libsnnfailsafe.so: $(SAFE_SRC) | $(BUILD)
	$(CC) $(CFLAGS_COMMON) -fPIC -shared src/snn_failsafe.c -o $@

$(BUILD)/test_snn_failsafe: host/test_snn_failsafe.c host/check.h $(SAFE_SRC) | $(BUILD)
	$(CC) $(CFLAGS_COMMON) host/test_snn_failsafe.c src/snn_failsafe.c -o $@ -lm

$(BUILD)/test_snn_link: host/test_snn_link.c host/check.h $(LINK_SRC) $(PROTOCOL)/cf_deck_uart.h | $(BUILD)
	$(CC) $(CFLAGS_COMMON) host/test_snn_link.c src/snn_link.c -o $@ -lm

$(BUILD)/test_deck_driver_uart1: host/test_deck_driver.c host/check.h $(DRIVER_SRC) $(LINK_SRC) $(SAFE_SRC) | $(BUILD)
	$(CC) $(CFLAGS_DRIVER) host/test_deck_driver.c src/snn_teensy_deck.c src/snn_link.c src/snn_failsafe.c \
	    -o $@ -lm

$(BUILD)/test_deck_driver_uart2: host/test_deck_driver.c host/check.h $(DRIVER_SRC) $(LINK_SRC) $(SAFE_SRC) | $(BUILD)
	$(CC) $(CFLAGS_DRIVER) -DCONFIG_DECK_SNN_TEENSY_UART2=1 \
	    host/test_deck_driver.c src/snn_teensy_deck.c src/snn_link.c src/snn_failsafe.c -o $@ -lm

test: $(BUILD)/test_snn_link $(BUILD)/test_snn_failsafe $(BUILD)/test_deck_driver_uart1 \
      $(BUILD)/test_deck_driver_uart2 host
	$(BUILD)/test_snn_link
	$(BUILD)/test_snn_failsafe
	$(BUILD)/test_deck_driver_uart1
	$(BUILD)/test_deck_driver_uart2
	$(PYTHON) gen/make_patch.py --check

patch:
	$(PYTHON) gen/make_patch.py

check-patch:
	$(PYTHON) gen/make_patch.py --check

apply-check:
	@test -n "$(CF_FIRMWARE_DIR)" || { echo "set CF_FIRMWARE_DIR to a crazyflie-firmware 2026.08 checkout"; exit 2; }
	git -C "$(CF_FIRMWARE_DIR)" apply --check "$(CURDIR)/crazyflie-firmware-2026.08.patch"

clean:
	rm -rf $(BUILD)
