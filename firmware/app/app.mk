# The node application images (docs/NODE.md). Included by the top-level Makefile after
# firmware/ports/msp430/msp430.mk, whose variables and functions it uses (MCU_OUT, mcu_cc,
# mcu_link, mcu_rtlib, crt0, libdqrt). Paths are relative to the repository root.
#
#   build/mcu/msp430f1611/node.elf (+ .hex)   the Shimmer2r node: UART, timer, ADC12, HMC5843
#   build/mcu/msp430f1611/node_sim.elf        the same application with the simulator's memory
#                                             transport instead of the drivers (dipahrs sim)
#   build/mcu/node_size.txt / .json           flash / RAM of both
# Both are part of `make firmware`; `make node-images` builds just them.

APP_MCU   := msp430f1611
APP_DIR   := firmware/app
APP_OUT   := $(MCU_OUT)/$(APP_MCU)/node
APP_ELF   := $(MCU_OUT)/$(APP_MCU)/node.elf
APP_SIM   := $(MCU_OUT)/$(APP_MCU)/node_sim.elf
# msp430mcu (Debian): register names (<msp430f1611.h>) and their addresses (periph.x, linked in
# as a script of symbol assignments) -- used by the board and driver files only.
MSP430MCU_DIR ?= /usr/msp430
APP_PERIPH := $(MSP430MCU_DIR)/lib/ldscripts/$(APP_MCU)/periph.x

# Code size decides: the F1611 has 48 KB of flash. The core at -Os is 83 KB for the MSP430
# (clang 14: mul.h's static inline primitives inlined everywhere). The core is built as in the
# filter bench image (-Os -fno-inline, mul.h's forced inlines kept: the fast per-sample path,
# the same cycles as `make mcu-bench`); since the set-up code shrank (wip/cold) the node image
# fits with it: 45.8 KB of 49,120 B. The smallest build, 4.5 KB smaller and ~1.7x slower per
# sample: APP_CORE_OPT='-Oz -fno-inline -DDIPAHRS_NO_FORCE_INLINE'.
APP_OPT      ?= -Oz
APP_CORE_OPT ?= -Os -fno-inline
APP_INC    := -Ifirmware/link/include -I$(APP_DIR)/include
APP_HW_INC := $(APP_INC) -I$(MSP430MCU_DIR)/include
APP_HDRS   := $(wildcard firmware/core/include/dipahrs/*.h firmware/core/src/*.h \
                firmware/link/include/dlink/*.h $(APP_DIR)/include/app/*.h $(APP_DIR)/msp430/*.h) \
              $(APP_DIR)/app.mk

APP_CORE_OBJ := $(patsubst firmware/core/src/%.c,$(APP_OUT)/core/%.o,$(wildcard firmware/core/src/*.c))
APP_LINK_OBJ := $(patsubst firmware/link/src/%.c,$(APP_OUT)/link/%.o,$(wildcard firmware/link/src/*.c))
APP_APP_OBJ  := $(patsubst $(APP_DIR)/src/%.c,$(APP_OUT)/app/%.o,$(wildcard $(APP_DIR)/src/*.c))
APP_COMMON   := $(MCU_OUT)/$(APP_MCU)/rt/crt0.o $(APP_CORE_OBJ) $(APP_LINK_OBJ) $(APP_APP_OBJ) \
                $(APP_OUT)/board/mem.o

$(APP_OUT)/core/%.o: firmware/core/src/%.c $(APP_HDRS)
	$(call mcu_cc,$(APP_MCU),$(APP_CORE_OPT) -Ifirmware/core/src)
$(APP_OUT)/link/%.o: firmware/link/src/%.c $(APP_HDRS)
	$(call mcu_cc,$(APP_MCU),$(APP_OPT) $(APP_INC))
$(APP_OUT)/app/%.o: $(APP_DIR)/src/%.c $(APP_HDRS)
	$(call mcu_cc,$(APP_MCU),$(APP_OPT) $(APP_INC))
$(APP_OUT)/board/%.o: $(APP_DIR)/msp430/%.c $(APP_HDRS)
	$(call mcu_cc,$(APP_MCU),$(APP_OPT) $(APP_HW_INC))

APP_LDDEPS := $(call mcu_rtlib,$(APP_MCU)) $(MCU_LDDIR)/$(APP_MCU).ld $(MCU_LDDIR)/dipahrs_sections.ld

# The Shimmer2r image. Should the code outgrow the F1611's 48 KB of flash, the link reports the
# overflow and leaves no node.elf, without failing `make firmware` (the simulator image, 1.8 KB
# smaller, still builds); any other link error fails.
$(APP_ELF): $(APP_COMMON) $(APP_OUT)/board/board_f1611.o $(APP_OUT)/board/sensors_shimmer2r.o $(APP_LDDEPS)
	@test -f $(APP_PERIPH) || { echo "$(APP_PERIPH) missing: install Debian's msp430mcu (or set MSP430MCU_DIR)"; exit 2; }
	@rm -f $@; if $(call mcu_link,$(APP_MCU),$@,$(filter %.o %.a,$^) $(APP_PERIPH) --error-limit=0) 2> $(APP_OUT)/node_link.log; then \
	    echo "  LD $@"; \
	elif grep -q "will not fit in region 'rom'" $(APP_OUT)/node_link.log; then \
	    echo "  LD $@: NOT BUILT, the image does not fit the MSP430F1611's flash ($$(grep -o 'overflowed by [0-9]* bytes' $(APP_OUT)/node_link.log | tail -1); see docs/NODE.md)"; \
	    rm -f $@; \
	else cat $(APP_OUT)/node_link.log; exit 1; fi

# The simulator image: the same objects with the memory transport board, the F1611's memory map.
$(APP_SIM): $(APP_COMMON) $(APP_OUT)/board/board_sim.o $(APP_LDDEPS)
	$(call mcu_link,$(APP_MCU),$@,$(filter %.o %.a,$^))

APP_IMAGES := $(APP_ELF) $(APP_SIM)

.PHONY: node-images node-size bench-node
node-images: $(APP_IMAGES)
	@if test -f $(APP_ELF); then $(MSP430_OBJCOPY) -O ihex $(APP_ELF) $(APP_ELF:.elf=.hex); fi

node-size: node-images
	@$(MCU_PY) -m dipahrs.mspsim size --size-tool $(MSP430_SIZE) --json $(MCU_OUT)/node_size.json \
	    $(wildcard $(APP_IMAGES)) | tee $(MCU_OUT)/node_size.txt
	@test -f $(APP_ELF) || echo "$(APP_ELF): not built (does not fit the flash)" | tee -a $(MCU_OUT)/node_size.txt

# Sizes and simulator cycles -> docs/NODE.md ("Measured"); needs the BROAD trials.
bench-node: setup node-images
	$(PY) scripts/bench_node.py $(BROAD)

# clang + ld.lld only for now (like the port's test images): with MSP430_CC=msp430-elf-gcc
# `make firmware` leaves the node images out (their link lines are lld's).
ifeq ($(MCU_IS_GCC),)
firmware: node-size
endif
