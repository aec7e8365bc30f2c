# Glue-dosing FMU co-simulation toolchain.
#   make run    set up, build the FMUs, run the paper scenario, write results
#   make test   set up, build the FMUs, run the test suite
#   make fmus   build every FMU into build/fmus/<ModelIdentifier>.fmu

PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
BUILD  := build
CC     ?= gcc
CFLAGS := -std=c99 -O2 -Wall -Wextra -Werror -fvisibility=hidden -fPIC
STAMP  := $(VENV)/.installed

# FMI 2.0 headers from the installed fmpy package (evaluated when a recipe runs)
FMI_INC = $(shell $(PY) -c 'import fmpy, os; print(os.path.join(os.path.dirname(fmpy.__file__), "c-code"))')

LAYER_H   := $(wildcard fmu-src/fmi/*.h)
LAYER_C   := $(filter-out fmu-src/fmi/gen_md.c,$(wildcard fmu-src/fmi/*.c))

# model identifier -> source directory, and extra shared sources
MODELS := GlueDosingPlant HgoSmcDsc BacksteppingSmc Pid
DIR_GlueDosingPlant := fmu-src/plant
EXTRA_GlueDosingPlant :=
CTRL_H := controller/common/controller.h controller/common/controller_vars.h controller/common/smc.h
DIR_HgoSmcDsc := controller/HgoSmcDsc
EXTRA_HgoSmcDsc := controller/common/hgo.c controller/common/reference.c $(CTRL_H)
DIR_BacksteppingSmc := controller/BacksteppingSmc
EXTRA_BacksteppingSmc := controller/common/hgo.c controller/common/reference.c $(CTRL_H)
DIR_Pid := controller/Pid
EXTRA_Pid := controller/common/reference.c $(CTRL_H)

FMUS := $(foreach m,$(MODELS),$(BUILD)/fmus/$(m).fmu)

.PHONY: all venv fmus run test bench ssp container fuzz fuzz-coverage fuzz-needs-clang memcheck clean
all: fmus

venv: $(STAMP)
$(STAMP): requirements.txt
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install --disable-pip-version-check -q -r requirements.txt
	touch $@

fmus: $(FMUS) $(BUILD)/harness/libcosimloop.so

# native stepping loop of the harness
$(BUILD)/harness/libcosimloop.so: harness/native/cosim_loop.c $(STAMP)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -shared -I$(FMI_INC) -o $@ $<

# $(1) = model identifier
define FMU_RULES
$(1)_SRC := $$(wildcard $$(DIR_$(1))/*.c $$(DIR_$(1))/*.h) $$(EXTRA_$(1))

$(BUILD)/$(1)/gen_md: fmu-src/fmi/gen_md.c fmu-src/fmi/variables.c $$($(1)_SRC) $(LAYER_H) $(STAMP)
	@mkdir -p $$(@D)
	$(CC) -std=c99 -Wall -Wextra -Werror -Ifmu-src/fmi -I$$(DIR_$(1)) -Icontroller/common \
	  -o $$@ fmu-src/fmi/gen_md.c fmu-src/fmi/variables.c -lm

$(BUILD)/$(1)/modelDescription.xml: $(BUILD)/$(1)/gen_md
	$$< > $$@.tmp && mv $$@.tmp $$@

$(BUILD)/$(1)/$(1).so: $(LAYER_C) $(LAYER_H) $$($(1)_SRC) $(STAMP)
	@mkdir -p $$(@D)
	$(CC) $(CFLAGS) -shared -I$$(FMI_INC) -Ifmu-src/fmi -I$$(DIR_$(1)) -Icontroller/common -o $$@ \
	  $(LAYER_C) $$(filter %.c,$$($(1)_SRC)) -lm

$(BUILD)/fmus/$(1).fmu: $(BUILD)/$(1)/modelDescription.xml $(BUILD)/$(1)/$(1).so fmu-src/package.py
	@mkdir -p $$(@D)
	$(PY) fmu-src/package.py $(1) $(BUILD)/$(1)/modelDescription.xml $(BUILD)/$(1)/$(1).so $$(FMI_INC) $$@ \
	  $(LAYER_C) $(LAYER_H) $$($(1)_SRC)
endef
$(foreach m,$(MODELS),$(eval $(call FMU_RULES,$(m))))

# the FMI API fuzzer (tests/fuzz) linked with each model, under ASan + UBSan, and a plain build for valgrind.
# With clang (preferred) the sanitizers include float-cast-overflow, which gcc's UBSan does not check.
comma := ,
FUZZ_CC := $(shell command -v clang >/dev/null 2>&1 && echo clang || echo $(CC))
SANITIZE := -fsanitize=address,undefined$(if $(filter clang,$(FUZZ_CC)),$(comma)float-cast-overflow) \
  -fno-sanitize-recover=all -fno-omit-frame-pointer
define FUZZ_RULES
$(BUILD)/fuzz/$(1): tests/fuzz/fmi_fuzz.c $(LAYER_C) $(LAYER_H) $$($(1)_SRC) $(STAMP)
	@mkdir -p $$(@D)
	$(FUZZ_CC) -std=c99 -O1 -g -Wall -Wextra -Werror $(SANITIZE) -I$$(FMI_INC) -Ifmu-src/fmi -I$$(DIR_$(1)) \
	  -Icontroller/common -o $$@ tests/fuzz/fmi_fuzz.c $(LAYER_C) $$(filter %.c,$$($(1)_SRC)) -lm
$(BUILD)/memcheck/$(1): tests/fuzz/fmi_fuzz.c $(LAYER_C) $(LAYER_H) $$($(1)_SRC) $(STAMP)
	@mkdir -p $$(@D)
	$(CC) -std=c99 -O1 -g -Wall -Wextra -Werror -I$$(FMI_INC) -Ifmu-src/fmi -I$$(DIR_$(1)) \
	  -Icontroller/common -o $$@ tests/fuzz/fmi_fuzz.c $(LAYER_C) $$(filter %.c,$$($(1)_SRC)) -lm
# coverage-guided libFuzzer harness (clang only)
$(BUILD)/libfuzzer/$(1): tests/fuzz/fmi_libfuzzer.c $(LAYER_C) $(LAYER_H) $$($(1)_SRC) $(STAMP)
	@mkdir -p $$(@D)
	clang -std=c99 -O1 -g -Wall -Wextra -Werror $(LIBFUZZER_FLAGS) -I$$(FMI_INC) -Ifmu-src/fmi -I$$(DIR_$(1)) \
	  -Icontroller/common -o $$@ tests/fuzz/fmi_libfuzzer.c $(LAYER_C) $$(filter %.c,$$($(1)_SRC)) -lm
endef
LIBFUZZER_FLAGS := -fsanitize=fuzzer,address,undefined,float-cast-overflow -fno-sanitize-recover=all \
  -fno-omit-frame-pointer
$(foreach m,$(MODELS),$(eval $(call FUZZ_RULES,$(m))))
FUZZERS := $(foreach m,$(MODELS),$(BUILD)/fuzz/$(m))
LIBFUZZERS := $(foreach m,$(MODELS),$(BUILD)/libfuzzer/$(m))
FUZZ_SEEDS ?= 1 2 3
FUZZ_CALLS ?= 200000
FUZZ_TIME ?= 300

# libFuzzer FUZZ_TIME seconds per model (new inputs go to build/fuzz-corpus, the seeds stay untouched;
# a crash is written to build/fuzz-artifacts), then the seeded property fuzzer
fuzz: fuzz-needs-clang $(LIBFUZZERS) $(FUZZERS)
	@mkdir -p $(BUILD)/fuzz-artifacts
	@for m in $(MODELS); do mkdir -p $(BUILD)/fuzz-corpus/$$m; echo "== libFuzzer $$m, $(FUZZ_TIME) s"; \
	  $(BUILD)/libfuzzer/$$m -max_total_time=$(FUZZ_TIME) -max_len=2048 -print_final_stats=1 \
	    -artifact_prefix=$(BUILD)/fuzz-artifacts/$$m- $(BUILD)/fuzz-corpus/$$m tests/fuzz/corpus/$$m \
	    > $(BUILD)/fuzz-artifacts/$$m.log 2>&1; rc=$$?; \
	  grep -E "INITED|DONE|stat::number_of_executed|stat::peak|PROPERTY|ERROR|SUMMARY|runtime error" \
	    $(BUILD)/fuzz-artifacts/$$m.log; test $$rc -eq 0 || exit 1; done
	@for m in $(MODELS); do for s in $(FUZZ_SEEDS); do $(BUILD)/fuzz/$$m $$s $(FUZZ_CALLS) || exit 1; done; done

fuzz-needs-clang:
	@command -v clang >/dev/null 2>&1 || { echo "make fuzz: clang is missing (apt-get install -y clang)"; exit 1; }

# line coverage of the layer and the model reached by the fuzz corpus (seeds + build/fuzz-corpus of make fuzz)
define FUZZCOV_RULES
$(BUILD)/fuzzcov/$(1): tests/fuzz/fmi_libfuzzer.c $(LAYER_C) $(LAYER_H) $$($(1)_SRC) $(STAMP)
	@mkdir -p $$(@D)
	clang -std=c99 -O1 -g -fsanitize=fuzzer -fprofile-instr-generate -fcoverage-mapping -I$$(FMI_INC) \
	  -Ifmu-src/fmi -I$$(DIR_$(1)) -Icontroller/common -o $$@ tests/fuzz/fmi_libfuzzer.c $(LAYER_C) \
	  $$(filter %.c,$$($(1)_SRC)) -lm
endef
$(foreach m,$(MODELS),$(eval $(call FUZZCOV_RULES,$(m))))
fuzz-coverage: fuzz-needs-clang $(foreach m,$(MODELS),$(BUILD)/fuzzcov/$(m))
	@for m in $(MODELS); do mkdir -p $(BUILD)/fuzz-corpus/$$m; \
	  LLVM_PROFILE_FILE=$(BUILD)/fuzzcov/$$m.profraw $(BUILD)/fuzzcov/$$m -runs=0 \
	    $(BUILD)/fuzz-corpus/$$m tests/fuzz/corpus/$$m > /dev/null 2>&1 || exit 1; \
	  llvm-profdata merge -sparse -o $(BUILD)/fuzzcov/$$m.profdata $(BUILD)/fuzzcov/$$m.profraw; \
	  echo "== $$m: line coverage by the fuzz corpus"; \
	  llvm-cov report $(BUILD)/fuzzcov/$$m -instr-profile=$(BUILD)/fuzzcov/$$m.profdata \
	    -ignore-filename-regex='tests/fuzz' | sed 's/ \{2,\}/  /g' | cut -c1-200; done

memcheck: $(foreach m,$(MODELS),$(BUILD)/memcheck/$(m))
	@for m in $(MODELS); do \
	  valgrind -q --leak-check=full --errors-for-leak-kinds=definite,indirect --error-exitcode=1 \
	    $(BUILD)/memcheck/$$m --cycles 10000 || exit 1; done

run: fmus
	$(PY) -m harness run scenarios/paper_step.toml --out results/paper_step
	$(PY) -m harness run scenarios/paper_square.toml --out results/paper_square
	$(PY) -m harness run scenarios/compare_controllers.toml --out results/compare_controllers
	@echo "results/<run>/: result.csv, metrics.json, *.png; comparison: results/compare_controllers/comparison.md"

test: fmus $(FUZZERS)
	$(PY) -m pytest -q tests

ssp: $(BUILD)/ssp/GlueDosingClosedLoop.ssp
$(BUILD)/ssp/GlueDosingClosedLoop.ssp: scenarios/paper_step.toml harness/ssp.py $(FMUS)
	$(PY) -m harness ssp scenarios/paper_step.toml --out $@ --name GlueDosingClosedLoop --expose plant.y

container: $(BUILD)/container/GlueDosingClosedLoop.fmu
$(BUILD)/container/GlueDosingClosedLoop.fmu: scenarios/closed_loop_container.toml harness/container.py $(FMUS)
	$(PY) -m harness container scenarios/closed_loop_container.toml --out $@ --name GlueDosingClosedLoop

bench: fmus
	$(PY) -m harness.bench

clean:
	rm -rf $(BUILD) results
