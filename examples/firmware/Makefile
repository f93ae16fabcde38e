# The exported header on an STM32F405 (Cortex-M4F), run under QEMU's netduinoplus2 board.
#   make DCOUPLING=../../build/release/apps/dcoupling SCENARIO=room_8_anchors.yaml PRECISION=float run
# Targets: header (BUILD/dc.h), firmware (BUILD/fw.elf), run (QEMU, output on stdout),
# size (text of the estimator and controller alone: BUILD/estimator.o).
# TEST_VECTORS=FILE.h compiles the library's range vectors in (tests/firmware does that).
DCOUPLING ?= dcoupling
SCENARIO ?= room_8_anchors.yaml
PRECISION ?= float
BUILD ?= build
TEST_VECTORS ?=

CC := arm-none-eabi-gcc
QEMU := qemu-system-arm
ARCH := -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard
CFLAGS := $(ARCH) -O2 -std=c99 -Wall -Wextra -Wdouble-promotion -Werror -ffunction-sections -fdata-sections \
          -I$(BUILD) $(if $(TEST_VECTORS),-DTEST_VECTORS='"$(abspath $(TEST_VECTORS))"')
LDFLAGS := $(ARCH) --specs=rdimon.specs -nostartfiles -T firmware.ld -Wl,--gc-sections

.PHONY: header firmware run size clean
header: $(BUILD)/dc.h
firmware: $(BUILD)/fw.elf

$(BUILD)/dc.h: $(SCENARIO)
	mkdir -p $(BUILD)
	$(DCOUPLING) export $(SCENARIO) --precision $(PRECISION) --prefix dc --out $@

$(BUILD)/%.o: %.c $(BUILD)/dc.h $(TEST_VECTORS)
	$(CC) $(CFLAGS) -c $< -o $@

$(BUILD)/fw.elf: $(BUILD)/startup.o $(BUILD)/main.o firmware.ld
	$(CC) $(LDFLAGS) $(BUILD)/startup.o $(BUILD)/main.o -lm -o $@

run: $(BUILD)/fw.elf
	$(QEMU) -M netduinoplus2 -nographic -semihosting-config enable=on,target=native -kernel $<

size: $(BUILD)/estimator.o
	arm-none-eabi-size $<

clean:
	rm -rf $(BUILD)
