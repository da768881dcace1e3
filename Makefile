# Tele-presence: one-command set-up, build, test and demo.
#   make demo   install what is missing, build (Release), run the main job (writes out/demo/)
#   make test   install what is missing, build, run the whole test suite through ctest
#   make bench  build and run the benchmark programs (prints JSON)
#   make format-check   clang-format --dry-run -Werror over every tracked C++ file
#   make lint           clang-tidy (.clang-tidy, findings are errors) over the project's sources
#   make check-layers   no library includes a header of a higher layer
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
