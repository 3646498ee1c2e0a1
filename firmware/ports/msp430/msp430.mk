# MSP430 images: start-up, run-time helpers, bench images, test images.
# Included by the top-level Makefile; every path is relative to the repository root.
# Targets: firmware (ELF + Intel-HEX + size report for both MCUs), mcu-test-images
# (what tests/test_msp430_*.py run), mcu-mul-cycles (cycle table of the primitives).
#
# Compiler: Debian clang 14 + ld.lld 14 (default), or MSP430_CC=msp430-elf-gcc
# (TI's MSP430-GCC; untested here, see docs/MSP430.md).

MCU_OUT      := build/mcu
MCU_PORT     := firmware/ports/msp430
MCU_LDDIR    := $(MCU_PORT)/ld
MCUS         := msp430f1611 msp430f5437a

MSP430_CC      ?= clang
MSP430_LD      ?= ld.lld
MSP430_AR      ?= llvm-ar
MSP430_OBJCOPY ?= llvm-objcopy
MSP430_SIZE    ?= llvm-size
MSP430_OPT     ?= -Os
# clang 14's MSP430 back end can crash or loop forever on some 64-bit code: never wait
# for it forever.
MSP430_TIMEOUT ?= timeout 300
HOST_CC        ?= gcc
MCU_PY         := PYTHONPATH=host $(PY_SYS)

MCU_WARN   := -std=c99 -Wall -Wextra -Werror -ffreestanding
MCU_CFLAGS := $(MCU_WARN) $(MSP430_OPT) -ffunction-sections -fdata-sections \
              -Ifirmware/core/include -I$(MCU_PORT)/include -I$(MCU_PORT)/bench

ifneq ($(findstring gcc,$(notdir $(MSP430_CC))),)
# msp430-elf-gcc: it knows both MCUs by name and brings its own helpers (libgcc; its
# multiplier variants may need e.g. -lmul_16 / -lmul_f5 -- set MSP430_GCC_LIBS).
MCU_IS_GCC        := 1
MCU_TGT_msp430f1611  := -mmcu=msp430f1611
MCU_TGT_msp430f5437a := -mmcu=msp430f5437a
MSP430_GCC_LIBS   ?= -lgcc
mcu_link = $(MSP430_CC) $(MCU_TGT_$(1)) -nostdlib -nostartfiles -T $(MCU_LDDIR)/$(1).ld \
           -L $(MCU_LDDIR) -Wl,--gc-sections -o $(2) $(3) $(MSP430_GCC_LIBS)
mcu_rtlib =
else
MCU_IS_GCC        :=
# clang 14 rejects every F5xx -mmcu: the F5437A gets the base ISA, the MPY32 helpers
# (-mhwmult=f5series) and its device macro by hand.
MCU_TGT_msp430f1611  := --target=msp430 -mmcu=msp430f1611
MCU_TGT_msp430f5437a := --target=msp430 -mhwmult=f5series -D__MSP430F5437A__
mcu_link = $(MSP430_LD) -T $(MCU_LDDIR)/$(1).ld -L $(MCU_LDDIR) --gc-sections -o $(2) $(3)
mcu_rtlib = $(MCU_OUT)/$(1)/libdqrt.a
endif

# $(call mcu_cc,MCU,EXTRA) -- compile $< to $@
mcu_cc = @echo "  CC $@" && mkdir -p $(@D) && $(MSP430_TIMEOUT) $(MSP430_CC) $(MCU_TGT_$(1)) $(MCU_CFLAGS) $(2) -c $< -o $@

.PHONY: firmware mcu-test-images mcu-mul-cycles mcu-clean

# ---------------------------------------------------------------- run-time library --
# libdqrt.a (clang only): crt0 is linked explicitly; the helpers are archive members,
# so an image links only the ones its code calls.
MCU_RT_SRC := $(MCU_PORT)/src

MCU_MPY_BASE_msp430f1611  := 0x0130
MCU_MPY_BASE_msp430f5437a := 0x04C0
define mcu_rt_rules
$(MCU_OUT)/$(1)/rt/crt0.o: $(MCU_RT_SRC)/crt0.S
	$$(call mcu_cc,$(1),)
$(MCU_OUT)/$(1)/rt/mspabi.o: $(MCU_RT_SRC)/mspabi.c
	$$(call mcu_cc,$(1),-mhwmult=none)
$(MCU_OUT)/$(1)/rt/mspabi_ll.o: $(MCU_RT_SRC)/mspabi_ll.S
	$$(call mcu_cc,$(1),)
$(MCU_OUT)/$(1)/rt/mspabi_hw.o: $(MCU_RT_SRC)/mspabi_hw.c
	$$(call mcu_cc,$(1),-mhwmult=none -DDQ_RT_SUFFIX=_hw -DDQ_RT_MPY_BASE=0x0130u)
$(MCU_OUT)/$(1)/rt/mspabi_f5hw.o: $(MCU_RT_SRC)/mspabi_hw.c
	$$(call mcu_cc,$(1),-mhwmult=none -DDQ_RT_SUFFIX=_f5hw -DDQ_RT_MPY_BASE=0x04C0u)
$(MCU_OUT)/$(1)/rt/mspabi_shift.o: $(MCU_RT_SRC)/mspabi_shift.S
	$$(call mcu_cc,$(1),)
$(MCU_OUT)/$(1)/rt/mem.o: $(MCU_RT_SRC)/mem.c
	$$(call mcu_cc,$(1),-mhwmult=none -fno-builtin)
# engineer E (wip/asm): the Q30 product / sum-of-products kernels of mul.h's MPY16 path
$(MCU_OUT)/$(1)/rt/qmath_msp430.o: firmware/core/src/msp430/qmath_msp430.S
	$$(call mcu_cc,$(1),-DDQ_ASM_MPY_BASE=$(MCU_MPY_BASE_$(1)))
$(MCU_OUT)/$(1)/libdqrt.a: $(MCU_OUT)/$(1)/rt/mspabi.o $(MCU_OUT)/$(1)/rt/mspabi_ll.o \
                           $(MCU_OUT)/$(1)/rt/mspabi_hw.o $(MCU_OUT)/$(1)/rt/mspabi_f5hw.o \
                           $(MCU_OUT)/$(1)/rt/mem.o $(MCU_OUT)/$(1)/rt/mspabi_shift.o \
                           $(MCU_OUT)/$(1)/rt/qmath_msp430.o
	@rm -f $$@ && $(MSP430_AR) rcs $$@ $$^
endef
$(foreach m,$(MCUS),$(eval $(call mcu_rt_rules,$(m))))


# ------------------------------------------------------------------ bench images --
# An image = crt0 + bench driver + bench loop + a kernel + an input block (blob.S).
MCU_BENCH := $(MCU_PORT)/bench

define mcu_bench_rules
$(MCU_OUT)/$(1)/bench/bench_run.o: $(MCU_BENCH)/bench_run.c $(MCU_BENCH)/bench.h
	$$(call mcu_cc,$(1),)
$(MCU_OUT)/$(1)/bench/bench_msp430.o: $(MCU_BENCH)/bench_msp430.c $(MCU_BENCH)/bench.h
	$$(call mcu_cc,$(1),)
$(MCU_OUT)/$(1)/bench/toy_kernel.o: $(MCU_BENCH)/toy_kernel.c $(MCU_BENCH)/bench.h \
                                    firmware/core/include/dipahrs/mul.h
	$$(call mcu_cc,$(1),)
$(MCU_OUT)/$(1)/bench/toy_block.o: $(MCU_BENCH)/blob.S $(MCU_OUT)/toy_block.bin
	$$(call mcu_cc,$(1),-DDQ_BENCH_BLOB='"$(MCU_OUT)/toy_block.bin"')
$(MCU_OUT)/$(1)/toy_bench.elf: $(MCU_OUT)/$(1)/rt/crt0.o $(MCU_OUT)/$(1)/bench/bench_msp430.o \
        $(MCU_OUT)/$(1)/bench/bench_run.o $(MCU_OUT)/$(1)/bench/toy_kernel.o \
        $(MCU_OUT)/$(1)/bench/toy_block.o $$(call mcu_rtlib,$(1)) $(MCU_LDDIR)/$(1).ld \
        $(MCU_LDDIR)/dipahrs_sections.ld
	$$(call mcu_link,$(1),$$@,$$(filter %.o %.a,$$^))
endef
$(foreach m,$(MCUS),$(eval $(call mcu_bench_rules,$(m))))

MCU_BLOCKS_PY := scripts/msp430_blocks.py

$(MCU_OUT)/toy_block.bin: $(MCU_BLOCKS_PY) host/dipahrs/mspsim.py
	@mkdir -p $(@D)
	$(PY_SYS) $(MCU_BLOCKS_PY) toy --seed 1 -o $@

%.hex: %.elf
	$(MSP430_OBJCOPY) -O ihex $< $@

MCU_IMAGES := $(foreach m,$(MCUS),$(MCU_OUT)/$(m)/toy_bench.elf $(MCU_OUT)/$(m)/filter_bench.elf)

firmware: $(MCU_IMAGES) $(MCU_IMAGES:.elf=.hex)
	@$(MCU_PY) -m dipahrs.mspsim size --size-tool $(MSP430_SIZE) --json $(MCU_OUT)/size.json \
	    $(MCU_IMAGES) | tee $(MCU_OUT)/size.txt

# ------------------------------------------------------------------- test images --
# Run by tests/test_msp430_*.py on the simulated F1611 (clang only). Input blocks are
# generated with fixed seeds; the tests read them back from the images and compute the
# expected results in Python.
MCU_T      := $(MCU_OUT)/test
MCU_TSRC   := $(MCU_PORT)/tests
MCU_F1     := msp430f1611
MCU_F1OUT  := $(MCU_OUT)/$(MCU_F1)
MCU_TBENCH := $(MCU_F1OUT)/rt/crt0.o $(MCU_F1OUT)/bench/bench_msp430.o $(MCU_F1OUT)/bench/bench_run.o

# test copy of the run-time library: the _f5hw helpers at the F1xx multiplier's base,
# so the simulator (whose multiplier sits at 0x130) can run them
$(MCU_T)/rt/mspabi_f5hw_at130.o: $(MCU_RT_SRC)/mspabi_hw.c
	$(call mcu_cc,$(MCU_F1),-mhwmult=none -DDQ_RT_SUFFIX=_f5hw -DDQ_RT_MPY_BASE=0x0130u)
$(MCU_T)/libdqrt_test.a: $(MCU_F1OUT)/rt/mspabi.o $(MCU_F1OUT)/rt/mspabi_ll.o \
                         $(MCU_F1OUT)/rt/mspabi_hw.o $(MCU_T)/rt/mspabi_f5hw_at130.o \
                         $(MCU_F1OUT)/rt/mspabi_shift.o $(MCU_F1OUT)/rt/qmath_msp430.o
	@rm -f $@ && $(MSP430_AR) rcs $@ $^

MUL_H := firmware/core/include/dipahrs/mul.h firmware/core/include/dipahrs/qmath.h $(MCU_BENCH)/bench.h

$(MCU_T)/mul_kernel_mpy16.o: $(MCU_TSRC)/mul_kernel.c $(MUL_H)
	$(call mcu_cc,$(MCU_F1),)
$(MCU_T)/mul_kernel_mpy16_irqsafe.o: $(MCU_TSRC)/mul_kernel.c $(MUL_H)
	$(call mcu_cc,$(MCU_F1),-DDIPAHRS_MUL_IRQ_SAFE=1)
$(MCU_T)/mul_kernel_mpy32_at130.o: $(MCU_TSRC)/mul_kernel.c $(MUL_H)
	$(call mcu_cc,$(MCU_F1),-DDIPAHRS_MUL_IMPL=DIPAHRS_MUL_MSP430_MPY32 -DDIPAHRS_MUL_MPY_BASE=0x0130u)
$(MCU_T)/mul_kernel_portable.o: $(MCU_TSRC)/mul_kernel.c $(MUL_H)
	$(call mcu_cc,$(MCU_F1),-DDIPAHRS_MUL_IMPL=DIPAHRS_MUL_PORTABLE)
$(MCU_T)/toy_kernel_portable.o: $(MCU_BENCH)/toy_kernel.c $(MUL_H)
	$(call mcu_cc,$(MCU_F1),-DDIPAHRS_MUL_IMPL=DIPAHRS_MUL_PORTABLE)
$(MCU_T)/mspabi_kernel_%.o: $(MCU_TSRC)/mspabi_kernel.c $(MCU_BENCH)/bench.h
	@mkdir -p $(@D) && $(MSP430_TIMEOUT) $(MSP430_CC) --target=msp430 -mhwmult=$* $(MCU_CFLAGS) -c $< -o $@
$(MCU_T)/irq_kernel_plain.o: $(MCU_TSRC)/irq_kernel.c $(MUL_H)
	$(call mcu_cc,$(MCU_F1),)
$(MCU_T)/irq_kernel_safe.o: $(MCU_TSRC)/irq_kernel.c $(MUL_H)
	$(call mcu_cc,$(MCU_F1),-DDIPAHRS_MUL_IRQ_SAFE=1)
$(MCU_T)/crt0_kernel.o: $(MCU_TSRC)/crt0_kernel.c $(MCU_BENCH)/bench.h
	$(call mcu_cc,$(MCU_F1),)
$(MCU_T)/timing_kernel.o: $(MCU_TSRC)/timing_kernel.c $(MCU_BENCH)/bench.h
	$(call mcu_cc,$(MCU_F1),)
$(MCU_T)/timing_seq.o: $(MCU_TSRC)/timing_seq.S
	$(call mcu_cc,$(MCU_F1),)
$(MCU_T)/mul_cycles.o: $(MCU_TSRC)/mul_cycles.c $(MUL_H)
	$(call mcu_cc,$(MCU_F1),)
$(MCU_T)/mul_cycles_hw.o: $(MCU_TSRC)/mul_cycles_hw.c $(MCU_TSRC)/mul_cycles_loops.h $(MUL_H)
	$(call mcu_cc,$(MCU_F1),)
$(MCU_T)/mul_cycles_portable.o: $(MCU_TSRC)/mul_cycles_portable.c $(MCU_TSRC)/mul_cycles_loops.h $(MUL_H)
	$(call mcu_cc,$(MCU_F1),)

# input blocks and their objects (real targets, not intermediates: the host programs
# and the tests read them)
MCU_TEST_BLOCKS := $(patsubst %,$(MCU_T)/%_block.bin,mul mspabi mspabi_mul toy cycles stack4 stack12 irq timing)
$(MCU_T)/%_block.bin: $(MCU_BLOCKS_PY) host/dipahrs/mspsim.py
	@mkdir -p $(@D)
	$(PY_SYS) $(MCU_BLOCKS_PY) $* --seed 20240611 -o $@
$(MCU_T)/%_block.o: $(MCU_BENCH)/blob.S $(MCU_T)/%_block.bin
	$(call mcu_cc,$(MCU_F1),-DDQ_BENCH_BLOB='"$(MCU_T)/$*_block.bin"')

# $(1) image name, $(2) kernel objects, $(3) block name
define mcu_test_image
$(MCU_T)/$(1).elf: $(MCU_TBENCH) $(2) $(MCU_T)/$(3)_block.o $(MCU_T)/libdqrt_test.a \
                   $(MCU_LDDIR)/$(MCU_F1).ld $(MCU_LDDIR)/dipahrs_sections.ld
	$$(call mcu_link,$(MCU_F1),$$@,$$(filter %.o %.a,$$^))
MCU_TEST_IMAGES += $(MCU_T)/$(1).elf
endef
$(eval $(call mcu_test_image,mul_mpy16,$(MCU_T)/mul_kernel_mpy16.o,mul))
$(eval $(call mcu_test_image,mul_mpy16_irqsafe,$(MCU_T)/mul_kernel_mpy16_irqsafe.o,mul))
$(eval $(call mcu_test_image,mul_mpy32_at130,$(MCU_T)/mul_kernel_mpy32_at130.o,mul))
$(eval $(call mcu_test_image,mul_portable,$(MCU_T)/mul_kernel_portable.o,mul))
$(eval $(call mcu_test_image,mspabi_none,$(MCU_T)/mspabi_kernel_none.o,mspabi))
$(eval $(call mcu_test_image,mspabi_16bit,$(MCU_T)/mspabi_kernel_16bit.o,mspabi_mul))
$(eval $(call mcu_test_image,mspabi_f5series,$(MCU_T)/mspabi_kernel_f5series.o,mspabi_mul))
$(eval $(call mcu_test_image,toy_bench,$(MCU_F1OUT)/bench/toy_kernel.o,toy))
$(eval $(call mcu_test_image,toy_bench_nohw,$(MCU_T)/toy_kernel_portable.o,toy))
$(eval $(call mcu_test_image,toy_bad_block,$(MCU_F1OUT)/bench/toy_kernel.o,mul))
$(eval $(call mcu_test_image,crt0_stack4,$(MCU_T)/crt0_kernel.o,stack4))
$(eval $(call mcu_test_image,crt0_stack12,$(MCU_T)/crt0_kernel.o,stack12))
$(eval $(call mcu_test_image,irq_plain,$(MCU_T)/irq_kernel_plain.o,irq))
$(eval $(call mcu_test_image,irq_safe,$(MCU_T)/irq_kernel_safe.o,irq))
$(eval $(call mcu_test_image,timing,$(MCU_T)/timing_kernel.o $(MCU_T)/timing_seq.o,timing))
$(eval $(call mcu_test_image,mul_cycles,$(MCU_T)/mul_cycles.o $(MCU_T)/mul_cycles_hw.o $(MCU_T)/mul_cycles_portable.o,cycles))

# host programs (gcc): the same kernels with the portable multiply, strict and UBSan
HOST_OUT    := build/host
HOST_CFLAGS := -std=c99 -Wall -Wextra -Werror -pedantic -O2 -fsanitize=undefined \
               -fno-sanitize-recover=all -Ifirmware/core/include -I$(MCU_BENCH)
HOST_BENCH  := $(MCU_BENCH)/bench_host.c $(MCU_BENCH)/bench_run.c

$(HOST_OUT)/toy_bench: $(HOST_BENCH) $(MCU_BENCH)/toy_kernel.c $(MUL_H)
	@mkdir -p $(@D)
	$(HOST_CC) $(HOST_CFLAGS) -o $@ $(filter %.c,$^)
$(HOST_OUT)/mul_bench: $(HOST_BENCH) $(MCU_TSRC)/mul_kernel.c $(MUL_H)
	@mkdir -p $(@D)
	$(HOST_CC) $(HOST_CFLAGS) -o $@ $(filter %.c,$^)

# engineer E (wip/asm): the assembly kernels called directly (tests/test_msp430_asm.py writes
# its blocks into the image's 8 KB slot)
$(MCU_T)/asm_kernel.o: $(MCU_TSRC)/asm_kernel.c $(MUL_H)
	$(call mcu_cc,$(MCU_F1),)
$(MCU_T)/asm_block_empty.bin: host/dipahrs/mspsim.py
	@mkdir -p $(@D)
	$(MCU_PY) -c "import sys; from dipahrs.mspsim import bench_block; sys.stdout.buffer.write(bench_block([], 33))" > $@
$(MCU_T)/asm_block.o: $(MCU_BENCH)/blob.S $(MCU_T)/asm_block_empty.bin
	$(call mcu_cc,$(MCU_F1),-DDQ_BENCH_BLOB='"$(MCU_T)/asm_block_empty.bin"' -DDQ_BENCH_RESERVE=8192)
$(MCU_T)/asm.elf: $(MCU_TBENCH) $(MCU_T)/asm_kernel.o $(MCU_T)/asm_block.o $(MCU_T)/libdqrt_test.a \
                  $(MCU_LDDIR)/$(MCU_F1).ld $(MCU_LDDIR)/dipahrs_sections.ld
	$(call mcu_link,$(MCU_F1),$@,$(filter %.o %.a,$^))
MCU_TEST_IMAGES += $(MCU_T)/asm.elf

mcu-test-images: $(MCU_TEST_IMAGES) $(MCU_TEST_BLOCKS) $(MCU_OUT)/msp430f5437a/toy_bench.elf \
                 $(HOST_OUT)/toy_bench $(HOST_OUT)/mul_bench

mcu-mul-cycles: $(MCU_T)/mul_cycles.elf
	$(PY_SYS) scripts/msp430_mul_cycles.py $< --json $(MCU_OUT)/mul_cycles.json

mcu-clean:
	rm -rf $(MCU_OUT) $(HOST_OUT)

# ------------------------------------------------------------------ filter images --
# The filter core (firmware/core, the same sources the host binding builds) + the
# filter bench kernel (bench/filter_kernel.c). The input-block slot is a fixed-capacity
# area of flash (DQ_BENCH_RESERVE bytes, a header of 0 records as linked); the host
# writes the real block (set-up + BROAD samples) into it before the run
# (dipahrs.mspsim.run_bench(block=...), scripts/mcu_bench.py).
CORE_SRCS   := $(wildcard firmware/core/src/*.c)
CORE_HDRS   := $(wildcard firmware/core/include/dipahrs/*.h firmware/core/src/*.h)
MCU_FILTER_RESERVE ?= 2048
# the F5437A image runs in dipahrs.msp430iss (mspdebug has no model of it); its slot is 1 KB:
# its low 41 KB of flash (below 64 KB, what the 16-bit build can address) also hold the portable
# particle loop, which the F1611 has in assembly
MCU_FILTER_RESERVE_msp430f1611 ?= $(MCU_FILTER_RESERVE)
MCU_FILTER_RESERVE_msp430f5437a ?= 1024
# -fno-inline: the header's static inline primitives inlined everywhere make 74 KB of code
# (measured), out of line 40 KB. The F5437A's MPY32 path is bigger: -Oz there.
MCU_CORE_OPT ?= $(MSP430_OPT) -fno-inline
MCU_CORE_OPT_msp430f1611 ?= $(MCU_CORE_OPT)
MCU_CORE_OPT_msp430f5437a ?= -Oz -fno-inline -DDIPAHRS_NO_FORCE_INLINE

define mcu_filter_rules
$(MCU_OUT)/$(1)/core/%.o: firmware/core/src/%.c $(CORE_HDRS)
	$$(call mcu_cc,$(1),-pedantic $(MCU_CORE_OPT_$(1)))
# (the slot object is named by its size: changing MCU_FILTER_RESERVE_* rebuilds it)
$(MCU_OUT)/$(1)/bench/filter_kernel.o: $(MCU_BENCH)/filter_kernel.c $(MCU_BENCH)/bench.h $(CORE_HDRS)
	$$(call mcu_cc,$(1),-pedantic)
$(MCU_OUT)/$(1)/bench/filter_block_$(MCU_FILTER_RESERVE_$(1)).o: $(MCU_BENCH)/blob.S $(MCU_OUT)/filter_block_empty.bin
	$$(call mcu_cc,$(1),-DDQ_BENCH_BLOB='"$(MCU_OUT)/filter_block_empty.bin"' -DDQ_BENCH_RESERVE=$(MCU_FILTER_RESERVE_$(1)))
$(MCU_OUT)/$(1)/filter_bench.elf: $(MCU_OUT)/$(1)/rt/crt0.o $(MCU_OUT)/$(1)/bench/bench_msp430.o \
        $(MCU_OUT)/$(1)/bench/bench_run.o $(MCU_OUT)/$(1)/bench/filter_kernel.o \
        $(patsubst firmware/core/src/%.c,$(MCU_OUT)/$(1)/core/%.o,$(CORE_SRCS)) \
        $(MCU_OUT)/$(1)/bench/filter_block_$(MCU_FILTER_RESERVE_$(1)).o $$(call mcu_rtlib,$(1)) $(if $(MCU_IS_GCC),$(MCU_OUT)/$(1)/rt/mem.o) \
        $(MCU_LDDIR)/$(1).ld \
        $(MCU_LDDIR)/dipahrs_sections.ld
	$$(call mcu_link,$(1),$$@,$$(filter %.o %.a,$$^))
endef
$(foreach m,$(MCUS),$(eval $(call mcu_filter_rules,$(m))))

$(MCU_OUT)/filter_block_empty.bin: host/dipahrs/mspsim.py
	@mkdir -p $(@D)
	$(MCU_PY) -c "import sys; from dipahrs.mspsim import bench_block; sys.stdout.buffer.write(bench_block([], 11))" > $@

MCU_FILTER_IMAGES := $(foreach m,$(MCUS),$(MCU_OUT)/$(m)/filter_bench.elf)

# The cycle / memory budget of the filter on the simulated F1611 (BROAD, N = 8/16/32):
# build/mcu/bench.json and the "MSP430" section of docs/PERFORMANCE.md.
.PHONY: mcu-bench
mcu-bench: setup $(MCU_OUT)/msp430f1611/filter_bench.elf
	$(PY) scripts/mcu_bench.py --broad $(BROAD) --json $(MCU_OUT)/bench.json --docs docs/PERFORMANCE.md

# Call-site cycle profile of one core function (default update_one; FUNC=propagate etc.) on the
# simulated F1611, BROAD trial 36 (scripts/mcu_profile.py; ~40 s).
FUNC ?= update_one
.PHONY: mcu-profile
mcu-profile: setup $(MCU_OUT)/msp430f1611/filter_bench.elf
	$(PY) scripts/mcu_profile.py $(MCU_OUT)/msp430f1611/filter_bench.elf $(FUNC) --broad $(BROAD)

# engineer F (round 2): pf.c's MSP430 assembly helpers in a test image (pf_kernel.c includes
# pf.c; the core objects minus pf.o resolve its references), tests/test_core_pf.py
$(MCU_T)/pf_kernel.o: $(MCU_TSRC)/pf_kernel.c firmware/core/src/pf.c $(CORE_HDRS) $(MCU_BENCH)/bench.h
	$(call mcu_cc,$(MCU_F1),-pedantic $(MCU_CORE_OPT_msp430f1611))
$(eval $(call mcu_test_image,pf_helpers,$(MCU_T)/pf_kernel.o $(filter-out %/core/pf.o,$(patsubst firmware/core/src/%.c,$(MCU_OUT)/$(MCU_F1)/core/%.o,$(CORE_SRCS))),mul))
mcu-test-images: $(MCU_T)/pf_helpers.elf

# engineer D (round 3, wip/in3): the input-side kernels (calib_apply, the low-pass) of
# firmware/core/src/msp430/in_msp430.S in libdqrt.a, and their direct test image
define mcu_in_rules
$(MCU_OUT)/$(1)/rt/in_msp430.o: firmware/core/src/msp430/in_msp430.S
	$$(call mcu_cc,$(1),-DDQ_ASM_MPY_BASE=$(MCU_MPY_BASE_$(1)))
$(MCU_OUT)/$(1)/libdqrt.a: $(MCU_OUT)/$(1)/rt/in_msp430.o
endef
$(foreach m,$(MCUS),$(eval $(call mcu_in_rules,$(m))))
$(MCU_T)/libdqrt_test.a: $(MCU_F1OUT)/rt/in_msp430.o
$(MCU_T)/in_kernel.o: $(MCU_TSRC)/in_kernel.c $(CORE_HDRS) $(MCU_BENCH)/bench.h
	$(call mcu_cc,$(MCU_F1),)
$(MCU_T)/in.elf: $(MCU_TBENCH) $(MCU_T)/in_kernel.o $(MCU_T)/asm_block.o $(MCU_T)/libdqrt_test.a \
                 $(MCU_LDDIR)/$(MCU_F1).ld $(MCU_LDDIR)/dipahrs_sections.ld
	$(call mcu_link,$(MCU_F1),$@,$(filter %.o %.a,$^))
mcu-test-images: $(MCU_T)/in.elf
# engineer B (wip/rot3): the Q15 rotation matrix and 16-bit rotation kernels (qmath.c's
# dq_rotmat14 / dq_rot16 on the MPY16), archive members of libdqrt.a and of the test library
define mcu_rot3_rules
$(MCU_OUT)/$(1)/rt/rot_msp430.o: firmware/core/src/msp430/rot_msp430.S
	$$(call mcu_cc,$(1),-DDQ_ASM_MPY_BASE=$(MCU_MPY_BASE_$(1)))
$(MCU_OUT)/$(1)/libdqrt.a: $(MCU_OUT)/$(1)/rt/rot_msp430.o
endef
$(foreach m,$(MCUS),$(eval $(call mcu_rot3_rules,$(m))))
$(MCU_T)/libdqrt_test.a: $(MCU_F1OUT)/rt/rot_msp430.o
# the kernels called directly (tests/test_core_rot.py writes its blocks into the 8 KB slot)
$(MCU_T)/rot_kernel.o: $(MCU_TSRC)/rot_kernel.c $(MUL_H)
	$(call mcu_cc,$(MCU_F1),)
$(MCU_T)/rot.elf: $(MCU_TBENCH) $(MCU_T)/rot_kernel.o $(MCU_T)/asm_block.o $(MCU_T)/libdqrt_test.a \
                  $(MCU_LDDIR)/$(MCU_F1).ld $(MCU_LDDIR)/dipahrs_sections.ld
	$(call mcu_link,$(MCU_F1),$@,$(filter %.o %.a,$^))
mcu-test-images: $(MCU_T)/rot.elf
# engineer C (round 3): the measurement chain's MSP430 code paths (qmath.c dq_vec3_norm16 /
# dq_vec3_dir / dq_atan2_fast_ba / dq_asin_ba, measure.c measure_tilt) in a test image against
# the Python models, tests/test_core_meas.py
$(MCU_T)/meas_kernel.o: $(MCU_TSRC)/meas_kernel.c $(CORE_HDRS) firmware/core/src/internal.h $(MCU_BENCH)/bench.h
	$(call mcu_cc,$(MCU_F1),-pedantic $(MCU_CORE_OPT_msp430f1611))
$(eval $(call mcu_test_image,meas_helpers,$(MCU_T)/meas_kernel.o $(patsubst firmware/core/src/%.c,$(MCU_OUT)/$(MCU_F1)/core/%.o,$(CORE_SRCS)),mul))
mcu-test-images: $(MCU_T)/meas_helpers.elf
# engineer A (round 3): pf.c's particle loop in assembly (firmware/core/src/msp430/pf_msp430.S,
# the MPY16 path of DIPAHRS_MUL_ASM), an archive member of libdqrt.a like qmath_msp430.o. It
# reads DIPAHRS_MAX_PARTICLES from dipahrs/config.h (its entry names carry it: a C/assembly mismatch fails to link).
define mcu_pf_asm_rules
$(MCU_OUT)/$(1)/rt/pf_msp430.o: firmware/core/src/msp430/pf_msp430.S firmware/core/include/dipahrs/config.h
	$$(call mcu_cc,$(1),-DDQ_ASM_MPY_BASE=$(MCU_MPY_BASE_$(1)))
$(MCU_OUT)/$(1)/libdqrt.a: $(MCU_OUT)/$(1)/rt/pf_msp430.o
endef
$(foreach m,$(MCUS),$(eval $(call mcu_pf_asm_rules,$(m))))
$(MCU_T)/libdqrt_test.a: $(MCU_F1OUT)/rt/pf_msp430.o
# engineer C2 (round 4, wip/meas4): the heading arithmetic (qmath.c's dq_atan2_fast_ba, the
# products of measure.c's quat_rot_z_mul) in firmware/core/src/msp430/meas_msp430.S, the
# DQ_MEAS_ASM path (F1611), an archive member of libdqrt.a and of the test library
define mcu_meas4_rules
$(MCU_OUT)/$(1)/rt/meas_msp430.o: firmware/core/src/msp430/meas_msp430.S
	$$(call mcu_cc,$(1),-DDQ_ASM_MPY_BASE=$(MCU_MPY_BASE_$(1)))
$(MCU_OUT)/$(1)/libdqrt.a: $(MCU_OUT)/$(1)/rt/meas_msp430.o
endef
$(foreach m,$(MCUS),$(eval $(call mcu_meas4_rules,$(m))))
$(MCU_T)/libdqrt_test.a: $(MCU_F1OUT)/rt/meas_msp430.o
# engineer B2 (round 4, wip/det4): unit_n's exact sum of squares (qmath.c, DQ_DET_ASM) in
# firmware/core/src/msp430/det_msp430.S, an archive member of libdqrt.a and of the test library
define mcu_det4_rules
$(MCU_OUT)/$(1)/rt/det_msp430.o: firmware/core/src/msp430/det_msp430.S
	$$(call mcu_cc,$(1),-DDQ_ASM_MPY_BASE=$(MCU_MPY_BASE_$(1)))
$(MCU_OUT)/$(1)/libdqrt.a: $(MCU_OUT)/$(1)/rt/det_msp430.o
endef
$(foreach m,$(MCUS),$(eval $(call mcu_det4_rules,$(m))))
$(MCU_T)/libdqrt_test.a: $(MCU_F1OUT)/rt/det_msp430.o
# the routine called directly, and dq_vec3_unit_z / dq_vec3_unit, in a test image
# (tests/test_core_det.py writes its blocks into the image's slot)
$(MCU_T)/det_kernel.o: $(MCU_TSRC)/det_kernel.c $(CORE_HDRS) firmware/core/src/internal.h $(MCU_BENCH)/bench.h
	$(call mcu_cc,$(MCU_F1),-pedantic $(MCU_CORE_OPT_msp430f1611))
$(eval $(call mcu_test_image,det_helpers,$(MCU_T)/det_kernel.o $(patsubst firmware/core/src/%.c,$(MCU_OUT)/$(MCU_F1)/core/%.o,$(CORE_SRCS)),mul))
mcu-test-images: $(MCU_T)/det_helpers.elf
# engineer E (round 5, wip/vec5): qmath.c's vec16 (dq_vec3_norm16 / dq_vec3_dir) in
# firmware/core/src/msp430/vec_msp430.S, the DQ_VEC_ASM path (F1611), an archive member of
# libdqrt.a and of the test library
define mcu_vec5_rules
$(MCU_OUT)/$(1)/rt/vec_msp430.o: firmware/core/src/msp430/vec_msp430.S
	$$(call mcu_cc,$(1),-DDQ_ASM_MPY_BASE=$(MCU_MPY_BASE_$(1)))
$(MCU_OUT)/$(1)/libdqrt.a: $(MCU_OUT)/$(1)/rt/vec_msp430.o
endef
$(foreach m,$(MCUS),$(eval $(call mcu_vec5_rules,$(m))))
$(MCU_T)/libdqrt_test.a: $(MCU_F1OUT)/rt/vec_msp430.o
# every assembly kernel includes the multiplier's register file and the save/restore macros
MCU_ASM_KERNELS := qmath in rot meas det pf vec
$(foreach m,$(MCUS),$(foreach k,$(MCU_ASM_KERNELS),$(eval $(MCU_OUT)/$(m)/rt/$(k)_msp430.o: firmware/core/src/msp430/mpy16.h)))
# engineer D (round 7, wip/asmtidy): the multiplier's register layout is defined once, in
# dipahrs/mpy_regs.h (mpy16.h includes it): the assembly kernels and the run-time helpers
# (mspabi_hw.c) rebuild when it changes; the core objects have it through CORE_HDRS
$(foreach m,$(MCUS),$(foreach k,$(MCU_ASM_KERNELS),$(eval $(MCU_OUT)/$(m)/rt/$(k)_msp430.o: firmware/core/include/dipahrs/mpy_regs.h)))
$(foreach m,$(MCUS),$(eval $(MCU_OUT)/$(m)/rt/mspabi_hw.o $(MCU_OUT)/$(m)/rt/mspabi_f5hw.o: firmware/core/include/dipahrs/mpy_regs.h))
$(MCU_T)/rt/mspabi_f5hw_at130.o: firmware/core/include/dipahrs/mpy_regs.h
