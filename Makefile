# Quick start: `make run` (build + render a scripted episode) and `make test` (build + every test).
BUILD_DIR ?= build
JOBS ?= $(shell nproc)
CTEST_ARGS ?=

.PHONY: deps configure build run test check bench clean

deps:
	@bash .ci/install-deps

configure: deps
	@cmake -S . -B $(BUILD_DIR) -DCMAKE_BUILD_TYPE=Release >/dev/null

build: configure
	@cmake --build $(BUILD_DIR) -j $(JOBS)

# the main job as it stands: a scripted expert episode of the default scene, as video + contact sheet
run: build
	@$(BUILD_DIR)/station/station showcase --out recordings

# every test, slow ones included
test: build
	@cd $(BUILD_DIR) && ctest --output-on-failure -j $(JOBS) $(CTEST_ARGS)

# the fast subset for the edit-compile-test loop
check: build
	@cd $(BUILD_DIR) && ctest --output-on-failure -j $(JOBS) -LE slow $(CTEST_ARGS)

bench: build
	@$(BUILD_DIR)/tests/bench/sim_bench --benchmark_format=json --benchmark_out=$(BUILD_DIR)/sim_bench.json
	@$(BUILD_DIR)/station/station bench

clean:
	@rm -rf $(BUILD_DIR)
