# Deck firmware builds. Every parity-relevant target uses -ffp-contract=off (docs/network.md).
#   make host       core library, deck_replay, deck_sim, store_trace, the in-process deck for the
#                   simulator (libdeck_inproc.so), unit-test binary (build/host/)
#   make test       run the C++ unit tests (includes the 10^6-frame fuzz)
#   make m7         cross-compile the core and the parity program for Cortex-M7 (build/m7/)
#   make qemu-test  run the M7 parity program under qemu-system-arm -M mps2-an500
#   make bench      print one JSON object (instruction counts per generator, flash/RAM, wire budget; builds
#                   the benchmark-only M7 variants m7_bench_cxx.elf and m7_bench_fma.elf)
#   make store-bench   erases and programs per weight upload on the real littlefs, before and after
#   make teensy-check  compile the Teensy board file against minimal Teensyduino stand-ins
#   make teensy-prep   generate build/generated/default_weights.h for PlatformIO (its include_dir)
# The compiled-in default weights are a build product: build/generated/default_weights.h is generated
# from the project's default model (DEFAULT_BLOB, models/default/weights.snnw) by the project's one C-header
# generator, training/snn/c_header.py (scripts/blob_header.py calls it). The C++ unit tests use their own
# fixed test blob (scripts/deck_blobgen.py test -> build/generated/test_blob.h), never the default.
CXX ?= g++
ARM_CXX ?= arm-none-eabi-g++
# The project venv when present (the scripts need numpy), else whatever python3 is on PATH.
PYTHON ?= $(if $(wildcard ../.venv/bin/python),../.venv/bin/python,python3)
BUILD := build
HOST := $(BUILD)/host
M7 := $(BUILD)/m7
GEN := $(BUILD)/generated
DEFAULT_BLOB ?= ../models/default/weights.snnw
DEFAULT_HDR := $(GEN)/default_weights.h
TEST_HDR := $(GEN)/test_blob.h

COMMON_FLAGS := -std=c++17 -O2 -ffp-contract=off -fno-exceptions -fno-rtti -Wall -Wextra -Wno-unused-function
HOST_FLAGS := $(COMMON_FLAGS) -g -I$(GEN)
M7_FLAGS := $(COMMON_FLAGS) -I$(GEN) -mcpu=cortex-m7 -mfpu=fpv5-d16 -mfloat-abi=hard -mthumb -ffunction-sections -fdata-sections

CORE_SRC := core/rng.cpp core/network.cpp core/blob.cpp core/crc32.cpp
APP_SRC := app/deck_app.cpp app/flight_log.cpp app/weight_store.cpp app/usb_server.cpp
CORE_HDR := $(wildcard core/*.h) protocol/cf_deck_uart.h
APP_HDR := $(wildcard app/*.h) protocol/deck_usb.h

.PHONY: host test m7 qemu-test bench store-bench teensy-check teensy-prep default-weights clean

host: $(HOST)/deck_replay $(HOST)/deck_sim $(HOST)/deck_parse $(HOST)/unit_tests $(HOST)/bench_step \
      $(HOST)/store_trace $(HOST)/libdeck_inproc.so

$(HOST)/libsnncore.a: $(CORE_SRC) $(CORE_HDR) | $(HOST)
	@rm -f $@
	@for f in $(CORE_SRC); do $(CXX) $(HOST_FLAGS) -c $$f -o $(HOST)/$$(basename $$f .cpp).o || exit 1; done
	ar rcs $@ $(patsubst core/%.cpp,$(HOST)/%.o,$(CORE_SRC))

$(HOST)/libdeckapp.a: $(APP_SRC) $(APP_HDR) $(CORE_HDR) | $(HOST)
	@rm -f $@
	@for f in $(APP_SRC); do $(CXX) $(HOST_FLAGS) -c $$f -o $(HOST)/app_$$(basename $$f .cpp).o || exit 1; done
	ar rcs $@ $(patsubst app/%.cpp,$(HOST)/app_%.o,$(APP_SRC))

$(HOST)/deck_replay: host/deck_replay.cpp $(HOST)/libsnncore.a
	$(CXX) $(HOST_FLAGS) $< $(HOST)/libsnncore.a -o $@

$(HOST)/deck_parse: host/deck_parse.cpp protocol/cf_deck_uart.h protocol/deck_usb.h | $(HOST)
	$(CXX) $(HOST_FLAGS) $< -o $@

$(HOST)/deck_sim: host/deck_sim.cpp $(HOST)/libdeckapp.a $(HOST)/libsnncore.a $(DEFAULT_HDR)
	$(CXX) $(HOST_FLAGS) $< $(HOST)/libdeckapp.a $(HOST)/libsnncore.a -lutil -o $@

# The deck's app and core as one position-independent library with a four-function C API, for the
# simulator's in-process deck (crazyflie_sim/deck/inproc.py); the same sources and flags as deck_sim.
$(HOST)/libdeck_inproc.so: host/deck_inproc.cpp $(APP_SRC) $(CORE_SRC) $(APP_HDR) $(CORE_HDR) $(DEFAULT_HDR)
	$(CXX) $(HOST_FLAGS) -fPIC -shared host/deck_inproc.cpp $(APP_SRC) $(CORE_SRC) -o $@.tmp && mv $@.tmp $@

# The weight store's file calls for a replay on the real littlefs (tests/deck/test_deck_littlefs.py).
$(HOST)/store_trace: host/store_trace.cpp $(HOST)/libdeckapp.a $(HOST)/libsnncore.a
	$(CXX) $(HOST_FLAGS) $< $(HOST)/libdeckapp.a $(HOST)/libsnncore.a -o $@

$(HOST)/bench_step: host/bench_step.cpp $(HOST)/libsnncore.a $(DEFAULT_HDR)
	$(CXX) $(HOST_FLAGS) $< $(HOST)/libsnncore.a -o $@

$(HOST)/unit_tests: $(wildcard tests/*.cpp tests/*.h) $(HOST)/libdeckapp.a $(HOST)/libsnncore.a $(TEST_HDR)
	$(CXX) $(HOST_FLAGS) $(wildcard tests/*.cpp) $(HOST)/libdeckapp.a $(HOST)/libsnncore.a -o $@

test: $(HOST)/unit_tests
	$(HOST)/unit_tests

$(HOST) $(M7) $(GEN):
	mkdir -p $@

# --- generated headers ------------------------------------------------------------------------------------
$(DEFAULT_HDR): $(DEFAULT_BLOB) scripts/blob_header.py ../training/snn/c_header.py | $(GEN)
	$(PYTHON) scripts/blob_header.py $(DEFAULT_BLOB) $@ snn_default_blob

$(GEN)/test_blob.snnw: scripts/deck_blobgen.py | $(GEN)
	$(PYTHON) scripts/deck_blobgen.py test $@

$(TEST_HDR): $(GEN)/test_blob.snnw scripts/blob_header.py ../training/snn/c_header.py
	$(PYTHON) scripts/blob_header.py $< $@ snn_test_blob

# --- Cortex-M7 (QEMU mps2-an500) ------------------------------------------------------------------------
# m7_replay.elf is deck_replay itself built for the M7 (files and arguments through semihosting), so the
# parity test runs the same blob and input on both and compares the output bytes. m7_bench.elf is
# bench_step. Both link the core with -ffp-contract=off.
M7_LINK := -T m7/mps2_an500.ld --specs=nano.specs --specs=rdimon.specs -u _printf_float -Wl,--gc-sections
M7_START := m7/startup.cpp

m7: $(M7)/m7_replay.elf $(M7)/m7_bench.elf $(M7)/m7_footprint.elf

# Benchmarked only, never flown or parity-tested: bench_step with the portable C++ loops instead of the
# M7's assembly ones (m7_bench_cxx.elf, still exact), and the same with fused multiply-add allowed
# (m7_bench_fma.elf, -ffp-contract=fast: not bit-exact with the reference; bench.py counts its spike flips).
M7_BENCH_VARIANTS := $(M7)/m7_bench_cxx.elf $(M7)/m7_bench_fma.elf
M7_BENCH_SRC := host/bench_step.cpp $(M7_START) $(CORE_SRC)
M7_BENCH_DEPS := $(M7_BENCH_SRC) m7/mps2_an500.ld $(CORE_HDR) $(DEFAULT_HDR)

$(M7)/m7_bench_cxx.elf: $(M7_BENCH_DEPS) | $(M7)
	$(ARM_CXX) $(M7_FLAGS) -DSNN_PORTABLE_LOOPS $(M7_BENCH_SRC) $(M7_LINK) -o $@

$(M7)/m7_bench_fma.elf: $(M7_BENCH_DEPS) | $(M7)
	$(ARM_CXX) $(M7_FLAGS) -ffp-contract=fast -DSNN_PORTABLE_LOOPS $(M7_BENCH_SRC) $(M7_LINK) -o $@

$(M7)/m7_footprint.elf: m7/footprint.cpp $(M7_START) m7/mps2_an500.ld $(CORE_SRC) $(APP_SRC) $(CORE_HDR) $(APP_HDR) $(DEFAULT_HDR) | $(M7)
	$(ARM_CXX) $(M7_FLAGS) m7/footprint.cpp $(M7_START) $(CORE_SRC) $(APP_SRC) $(M7_LINK) -o $@

$(M7)/m7_replay.elf: host/deck_replay.cpp $(M7_START) m7/mps2_an500.ld $(CORE_SRC) $(CORE_HDR) | $(M7)
	$(ARM_CXX) $(M7_FLAGS) host/deck_replay.cpp $(M7_START) $(CORE_SRC) $(M7_LINK) -o $@

$(M7)/m7_bench.elf: host/bench_step.cpp $(M7_START) m7/mps2_an500.ld $(CORE_SRC) $(CORE_HDR) $(DEFAULT_HDR) | $(M7)
	$(ARM_CXX) $(M7_FLAGS) host/bench_step.cpp $(M7_START) $(CORE_SRC) $(M7_LINK) -o $@

QEMU := qemu-system-arm -M mps2-an500 -nographic -monitor none -serial none

# A short parity run on the test blob with each generator and on the default model's blob (the pytest
# suite runs the long real-flight one).
qemu-test: $(M7)/m7_replay.elf $(HOST)/deck_replay
	$(PYTHON) scripts/m7_parity.py --build $(BUILD) --steps 3000 --default-blob $(DEFAULT_BLOB)

$(M7)/insn_count.so: m7/insn_count_plugin.c | $(M7)
	gcc -shared -fPIC -O2 -Wall -Wextra $< -o $@

bench: host m7 $(M7_BENCH_VARIANTS) $(M7)/insn_count.so
	$(PYTHON) scripts/bench.py --build $(BUILD)

# The weight store's flash work per upload on the real littlefs (littlefs-python, the Teensy's geometry):
# the store's recorded file calls, and the board file's previous sequence as the baseline (one JSON line).
store-bench: $(HOST)/store_trace
	$(HOST)/store_trace $(DEFAULT_BLOB) > $(HOST)/store_trace.jsonl
	$(PYTHON) scripts/littlefs_store.py $(HOST)/store_trace.jsonl

# --- Teensy compile check -------------------------------------------------------------------------------
# PlatformIO cannot fetch the Teensy platform here, so the board file is compiled (syntax and types) with
# the host g++ and the Arm g++ against minimal stand-ins of the Teensyduino declarations it uses.
teensy-check: $(DEFAULT_HDR)
	$(CXX) $(COMMON_FLAGS) -I$(GEN) -fsyntax-only -Iteensy/standins teensy/src/main.cpp
	$(ARM_CXX) $(M7_FLAGS) -fsyntax-only -Iteensy/standins teensy/src/main.cpp
	@echo "teensy board file compiles against the stand-ins"

# PlatformIO's include_dir is build/generated (platformio.ini): run this before `pio run -e teensy40`.
teensy-prep: $(DEFAULT_HDR)

# Regenerate the compiled-in default now, from the default model or any blob:
#   make default-weights [DEFAULT_BLOB=path/to/weights.snnw]   (then rebuild: make host m7)
default-weights: | $(GEN)
	$(PYTHON) scripts/blob_header.py $(DEFAULT_BLOB) $(DEFAULT_HDR) snn_default_blob

clean:
	rm -rf $(BUILD)
