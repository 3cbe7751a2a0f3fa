# Quick start: `make run` (build + start the station on the default scene) and `make test`
# (build + every test).
BUILD_DIR ?= build
JOBS ?= $(shell nproc)
CTEST_ARGS ?=
# torch's OpenMP threads spin while they wait by default; on a busy 2-core machine that starves
# the other thread (84 against 1,963 training samples/s measured by `station bench --policy`)
export OMP_WAIT_POLICY ?= passive

.PHONY: deps configure build station run test check bench fuzz clean default-policy

deps:
	@bash .ci/install-deps

configure: deps
	@cmake -S . -B $(BUILD_DIR) -DCMAKE_BUILD_TYPE=Release >/dev/null

# everything: the station, its tests and benchmarks
build: configure
	@cmake --build $(BUILD_DIR) -j $(JOBS)

# what `make run` runs and nothing more: the station binary and the web UI it serves
station: configure
	@cmake --build $(BUILD_DIR) -j $(JOBS) --target station web

# the main job: the live station on the default scene with its TRA policy; open the URL it prints
PORT ?= 8080
# every shipped checkpoint, each offered on the Live page where its scene is on screen; the
# state-mode ones first, so that a scene's picker starts on its faster policy
SHIPPED_CHECKPOINTS := $(sort $(filter-out %-pixels.pt,$(wildcard policy/checkpoints/*.pt))) \
                       $(sort $(filter %-pixels.pt,$(wildcard policy/checkpoints/*.pt)))

run: station
	@$(BUILD_DIR)/station/station serve --scene drawer --port $(PORT) --recordings recordings \
	  $(foreach checkpoint,$(SHIPPED_CHECKPOINTS),--policy $(checkpoint))

# every test, slow ones included
test: build
	@cd $(BUILD_DIR) && ctest --output-on-failure -j $(JOBS) $(CTEST_ARGS)

# the fast subset for the edit-compile-test loop
check: build
	@cd $(BUILD_DIR) && ctest --output-on-failure -j $(JOBS) -LE slow $(CTEST_ARGS)

# the TRA checkpoint `make run` drives the default scene with, made by the project's own pipeline
# (policy/checkpoints/README.md has the data, the metrics and what it scored): 400 clean and 400
# DART-noised expert demonstrations per drawer task, 20k steps with a cosine learning rate
DEFAULT_POLICY_DATA ?= $(BUILD_DIR)/default-policy-demos
default-policy: build
	@rm -rf $(DEFAULT_POLICY_DATA)
	@$(BUILD_DIR)/station/station demos --scene drawer --tasks training --episodes-per-task 400 \
	  --workers 2 --no-frames --out $(DEFAULT_POLICY_DATA) >/dev/null
	@$(BUILD_DIR)/station/station demos --scene drawer --tasks training --episodes-per-task 400 \
	  --seed-start 100000 --noise 0.01 --workers 2 --no-frames --out $(DEFAULT_POLICY_DATA) >/dev/null
	@rm -f policy/checkpoints/tra-drawer.pt policy/checkpoints/tra-drawer.pt.optimizer
	@$(BUILD_DIR)/station/station train --method tra --data $(DEFAULT_POLICY_DATA) --steps 20000 \
	  --lr-schedule cosine --holdout 0.1 --out policy/checkpoints/tra-drawer.pt \
	  --metrics policy/checkpoints/tra-drawer.metrics.jsonl
	@rm -f policy/checkpoints/tra-drawer.pt.optimizer
	@$(BUILD_DIR)/station/station policy-eval --policy policy/checkpoints/tra-drawer.pt \
	  --conditioning both --seeds 50 --json policy/checkpoints/tra-drawer.eval.json

# the libFuzzer targets (fuzz/), built with clang, FUZZ_SECONDS each (`make test` runs them 15 s each)
FUZZ_SECONDS ?= 600
fuzz: deps
	@BUILD=$(CURDIR)/build-fuzz fuzz/run.sh $(FUZZ_SECONDS)

bench: station
	@$(BUILD_DIR)/station/station bench
	@$(BUILD_DIR)/station/station bench-stream
	@$(BUILD_DIR)/station/station bench --eval

clean:
	@rm -rf $(BUILD_DIR)
