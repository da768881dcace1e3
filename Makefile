# Tele-presence: one-command set-up, build, test and demo.
#   make demo   install what is missing, build (Release), run the main job (writes out/demo/)
#   make test   install what is missing, build, run the whole test suite through ctest
#   make bench  build and run the benchmark programs (prints JSON)
#   make format-check   clang-format --dry-run -Werror over every tracked C++ file
#   make lint           clang-tidy (.clang-tidy, findings are errors) over the project's sources
#   make check-layers   no library includes a header of a higher layer
#   make fuzz       libFuzzer over every decoder and parser (clang; FUZZ_SECONDS per harness, default
#                   600), summary in out/fuzz/summary.json; not part of make test
#   make test-asan  the whole suite built with AddressSanitizer + UBSan (build-asan/)
#   make test-tsan  ThreadSanitizer over the threaded parts (build-tsan/)
BUILD_DIR ?= build
BUILD_TYPE ?= Release
OUT_DIR ?= out/demo
CTEST_ARGS ?=
JOBS ?= $(shell nproc)

CCACHE := $(shell command -v ccache 2>/dev/null)
CMAKE_FLAGS := -G Ninja -DCMAKE_BUILD_TYPE=$(BUILD_TYPE)
ifneq ($(CCACHE),)
CMAKE_FLAGS += -DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache
endif

.PHONY: all deps configure build test demo bench format format-check lint check-layers clean
.PHONY: fuzz fuzz-deps fuzz-build fuzz-seeds test-asan test-tsan

all: build

deps:
	@scripts/install_deps.sh

$(BUILD_DIR)/build.ninja: | deps
	cmake -S . -B $(BUILD_DIR) $(CMAKE_FLAGS)

configure: deps
	cmake -S . -B $(BUILD_DIR) $(CMAKE_FLAGS)

build: deps $(BUILD_DIR)/build.ninja
	cmake --build $(BUILD_DIR) -j $(JOBS)

test: build
	cd $(BUILD_DIR) && ctest --output-on-failure -j $(JOBS) $(CTEST_ARGS)

demo: build
	scripts/demo.sh $(BUILD_DIR) $(OUT_DIR)

bench: build
	scripts/bench.sh $(BUILD_DIR)

format:
	git ls-files '*.h' '*.cc' | xargs clang-format -i

format-check: deps
	@git ls-files '*.h' '*.cc' | xargs clang-format --dry-run -Werror && echo "format-check: clean"

lint: deps $(BUILD_DIR)/build.ninja
	scripts/lint.sh $(BUILD_DIR)

check-layers:
	@scripts/check_layers.sh

clean:
	rm -rf $(BUILD_DIR)

# Fuzzing (issue 17 part 1): its own clang build, never the GCC one.
FUZZ_BUILD_DIR ?= build-fuzz
FUZZ_OUT_DIR ?= out/fuzz
FUZZ_SECONDS ?= 600
# 1: libFuzzer -fork=1 -ignore_timeouts=1, so a harness goes on past the known OpenCV YAML hang
# (fuzz/known_issues/); the timeouts are still counted in the summary.
FUZZ_FORK ?= 1
FUZZ_CMAKE_FLAGS := -G Ninja -DCMAKE_BUILD_TYPE=Fuzz -DCMAKE_C_COMPILER=clang-14 \
  -DCMAKE_CXX_COMPILER=clang++-14 -DTP_FUZZ=ON -DTP_BUILD_TESTS=OFF -DTP_BUILD_BENCHMARKS=OFF
ifneq ($(CCACHE),)
FUZZ_CMAKE_FLAGS += -DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache
endif

fuzz-deps: deps
	@scripts/install_deps.sh --fuzz

fuzz-build: fuzz-deps
	cmake -S . -B $(FUZZ_BUILD_DIR) $(FUZZ_CMAKE_FLAGS)
	cmake --build $(FUZZ_BUILD_DIR) -j $(JOBS) --target fuzz_all

fuzz: fuzz-build
	FUZZ_SECONDS=$(FUZZ_SECONDS) FUZZ_FORK=$(FUZZ_FORK) fuzz/run_fuzz.sh $(FUZZ_BUILD_DIR) $(FUZZ_OUT_DIR)

# Rewrites the generated seeds (fuzz/corpus/*/gen_*) with the project's writers.
fuzz-seeds: fuzz-build
	$(FUZZ_BUILD_DIR)/fuzz/tp_fuzz_make_seeds fuzz/corpus

# Sanitizer builds (issue 17 part 2); not in make test or .ci/run (see scripts/sanitizers/README.md).
ASAN_BUILD_DIR ?= build-asan
TSAN_BUILD_DIR ?= build-tsan
SAN_CMAKE_FLAGS := -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DTP_BUILD_BENCHMARKS=OFF
ifneq ($(CCACHE),)
SAN_CMAKE_FLAGS += -DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache
endif

test-asan: deps
	cmake -S . -B $(ASAN_BUILD_DIR) $(SAN_CMAKE_FLAGS) -DTP_SANITIZE=address,undefined
	cmake --build $(ASAN_BUILD_DIR) -j $(JOBS)
	scripts/sanitizers/run_ctest.sh asan $(ASAN_BUILD_DIR) -j $(JOBS) $(CTEST_ARGS)

test-tsan: deps
	cmake -S . -B $(TSAN_BUILD_DIR) $(SAN_CMAKE_FLAGS) -DTP_SANITIZE=thread
	cmake --build $(TSAN_BUILD_DIR) -j $(JOBS) --target $$(scripts/sanitizers/run_ctest.sh tsan-targets)
	scripts/sanitizers/run_ctest.sh tsan $(TSAN_BUILD_DIR) -j $(JOBS) $(CTEST_ARGS)
