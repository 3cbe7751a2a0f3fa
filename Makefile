# Quick start: `make run` (build + start the station on the default scene) and `make test`
# (build + every test).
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

# the main job: the live station on the default scene; open the URL it prints
PORT ?= 8080
run: build
	@$(BUILD_DIR)/station/station serve --scene drawer --port $(PORT) --recordings recordings

# every test, slow ones included
test: build
	@cd $(BUILD_DIR) && ctest --output-on-failure -j $(JOBS) $(CTEST_ARGS)

# the fast subset for the edit-compile-test loop
check: build
	@cd $(BUILD_DIR) && ctest --output-on-failure -j $(JOBS) -LE slow $(CTEST_ARGS)

bench: build
	@$(BUILD_DIR)/tests/bench/sim_bench --benchmark_format=json --benchmark_out=$(BUILD_DIR)/sim_bench.json
	@$(BUILD_DIR)/station/station bench
	@$(BUILD_DIR)/station/station bench-stream

clean:
	@rm -rf $(BUILD_DIR)
