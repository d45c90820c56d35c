# onral: the user's entry point. Two settings steer every stage:
#   DATA_DIR  where the published datasets are (default data/datasets; `make data` fills it)
#   OUT_DIR   where artefacts go (default out)
# Both can be given as make variables (make experiments DATA_DIR=../shared/datasets) or
# as environment variables.
DATA_DIR ?= data/datasets
OUT_DIR ?= out
BUILD_DIR ?= build
JOBS ?= 2
export DATA_DIR OUT_DIR

BIN := $(BUILD_DIR)/bin

.PHONY: all deps configure build test test-sanitize test-slurm bench data experiments experiments-quick clean format format-check docs-check

all: build

deps:
	@bash scripts/install-deps.sh

$(BUILD_DIR)/CMakeCache.txt: | deps
	cmake -S . -B $(BUILD_DIR) -DCMAKE_BUILD_TYPE=Release

configure: deps $(BUILD_DIR)/CMakeCache.txt

# With EXECUTOR=slurm, JOBS counts Slurm jobs in flight: the build uses this machine's cores.
BUILD_JOBS ?= $(if $(filter slurm,$(EXECUTOR)),$(shell nproc),$(JOBS))

build: configure
	cmake --build $(BUILD_DIR) -j$(BUILD_JOBS)

test: build
	cd $(BUILD_DIR) && ctest --output-on-failure -j$(JOBS)

# The unit tests under AddressSanitizer and UndefinedBehaviorSanitizer, in their own build tree
# (-O1, debug info; no benchmarks); the pipeline's end-to-end runs (label pipeline) left out.
# Without the tests' shared precompiled header, so that a test missing an include fails here.
SANITIZE_DIR ?= build-sanitize
SANITIZE_ENV = ASAN_OPTIONS=detect_leaks=1:strict_string_checks=1:check_initialization_order=1 \
	UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
# Tests to leave out of the sanitizer run (a ctest -E regex); none today.
SANITIZE_EXCLUDE ?= ^$$
test-sanitize: deps
	cmake -S . -B $(SANITIZE_DIR) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" \
		-DONRAL_SANITIZE=address,undefined -DONRAL_BUILD_BENCH=OFF -DONRAL_TEST_PCH=OFF
	$(SANITIZE_ENV) cmake --build $(SANITIZE_DIR) -j$(JOBS)
	cd $(SANITIZE_DIR) && $(SANITIZE_ENV) ctest --output-on-failure -j$(JOBS) -LE pipeline -E '$(SANITIZE_EXCLUDE)'

bench: build
	@bash pipelines/bench.sh $(BUILD_DIR)

data:
	@bash data/download.sh $(DATA_DIR)

# Reruns every figure block of docs/ and README.md (scripts/docs_check.py) and fails when one
# differs from its page; blocks whose dataset is not in DATA_DIR are skipped.
docs-check: build
	@python3 scripts/docs_check.py --source . --bin $(BIN) --data-dir $(DATA_DIR) --work $(BUILD_DIR)/docs_check

# The runs are independent: JOBS of them side by side unless make was given its own -j
# (EXECUTOR=slurm: JOBS Slurm jobs at once; V=1: make's recipe lines instead of progress lines;
# docs/experiments.md).
RUN_JOBS = $(if $(filter -j%,$(MAKEFLAGS)),,-j$(JOBS))

experiments: build
	@$(MAKE) --no-print-directory $(RUN_JOBS) -f pipelines/experiments.mk BIN=$(abspath $(BIN)) experiments

experiments-quick: build
	@$(MAKE) --no-print-directory $(RUN_JOBS) -f pipelines/experiments.mk BIN=$(abspath $(BIN)) QUICK=1 experiments

# The quick experiments under a local one-node Slurm against a local run (installs slurm-wlm and
# munge, needs root and CY101 in DATA_DIR; a few minutes, so not part of make test; CI runs it).
test-slurm: build
	bash tests/pipeline/experiments_slurm_test.sh . $(BUILD_DIR) $(BUILD_DIR)/test_tmp/experiments_slurm

format: deps
	clang-format -i $$(git ls-files '*.h' '*.cc')

# Every C++ file as clang-format (.clang-format) writes it; CI runs it.
format-check: deps
	clang-format --dry-run --Werror $$(git ls-files '*.h' '*.cc')

clean:
	rm -rf $(BUILD_DIR)

# libFuzzer on every file parser (docs/fuzzing.md): a clang build in build-fuzz/, then each
# target for FUZZ_SECONDS; fails if one crashed (crashes in build-fuzz/crashes/<target>/).
FUZZ_SECONDS ?= 60
.PHONY: fuzz
fuzz:
	@JOBS=$(JOBS) bash scripts/fuzz.sh $(FUZZ_SECONDS)
