# roblm: the two quick-start commands are `make demo` and `make test`.
# Python: the active virtual environment's, else the project's own .venv (made with `python3 -m venv` on first use and
# put first on the PATH of every recipe), so that an externally managed python3 (Debian's, Ubuntu's: PEP 668) is never
# installed into.
VENV ?= .venv
ifeq ($(VIRTUAL_ENV),)
OWN_VENV := $(VENV)/bin/python
export VIRTUAL_ENV := $(abspath $(VENV))
export PATH := $(VIRTUAL_ENV)/bin:$(PATH)
endif
PY ?= python
# ALFRED's files: ROBLM_ALFRED, else ../shared/alfred where it exists, else a cache folder the `data` step fills
CACHE ?= $(or $(ROBLM_CACHE),$(HOME)/.cache/roblm)
ALFRED ?= $(abspath $(or $(ROBLM_ALFRED),$(wildcard ../shared/alfred),$(CACHE)/alfred))
LAYOUTS ?= $(or $(ROBLM_LAYOUTS),$(ALFRED)/layouts)
RUN ?= demo
OUT ?= results/$(RUN)

LLAMA_CMAKE ?= -DGGML_NATIVE=OFF -DLLAMA_BUILD_TESTS=OFF -DLLAMA_BUILD_EXAMPLES=OFF

.PHONY: install data demo prepare expert model test bench paper
install: $(OWN_VENV)
	@echo "roblm installs into $$($(PY) -c 'import sys; print(sys.prefix, "(Python", sys.version.split()[0] + ")")')"
	$(PY) -m pip install -q torch==2.13.0
	@# llama-cpp-python (the JSON-schema server of the tests) builds from source once (pip caches the wheel)
	CMAKE_ARGS="$(LLAMA_CMAKE)" CMAKE_BUILD_PARALLEL_LEVEL=$$(nproc) \
		$(PY) -m pip install -q -c cluster/constraints.txt 'llama-cpp-python[server]'
	@# the rest (2 GB of wheels) with uv, which unpacks and compiles in parallel: the same pinned versions in under a
	@# minute where pip takes two; pip where uv cannot (uv reads no pip.conf: an index only pip knows of)
	$(PY) -m pip install -q -c cluster/constraints.txt uv && $(PY) -m uv pip install -q --compile-bytecode \
		--python "$$($(PY) -c 'import sys; print(sys.executable)')" -c cluster/constraints.txt -e '.[test]' \
		|| $(PY) -m pip install -q -c cluster/constraints.txt -e '.[test]'
	@# xgrammar without its triton requirement (a 1 GB GPU compiler its CPU path never imports)
	$(PY) -m pip install -q --no-deps -c cluster/constraints.txt xgrammar apache-tvm-ffi

$(VENV)/bin/python:
	python3 -m venv $(VENV)

# No ALFRED data found: download the official files (resumable, progress bar, sha256 recorded) and say where.
data: install
	@if [ -e "$(ALFRED)/json_2.1.0.tar.xz" ] || [ -d "$(ALFRED)/json_2.1.0" ]; then echo "ALFRED data: $(ALFRED)"; \
	else echo "No ALFRED data in $(ALFRED): fetching the official files there"; roblm data fetch --dest "$(ALFRED)"; \
	test -f "$(ALFRED)/ai2thor_object_types.csv" || echo "Also put AI2-THOR's object-type table (ObjectType, \
	Actionable Properties, Default Compatible Receptacles columns) at $(ALFRED)/ai2thor_object_types.csv"; fi

prepare: data
	roblm prepare --alfred $(ALFRED) --layouts $(LAYOUTS) --out $(OUT)/data --summary-json $(OUT)/prepare.json

expert: prepare
	roblm simulate --planner expert --alfred $(ALFRED) --layouts $(LAYOUTS) --data $(OUT)/data --out $(OUT)/expert \
		--resume --summary-json $(OUT)/expert.json

MODEL ?= $(OUT)/model-none
# a fixed number of optimizer steps, not minutes: the demo's model and its figures are the same on every machine
TRAIN_STEPS ?= 2000

model: prepare
	@test -f $(MODEL)/model.safetensors || roblm train --data $(OUT)/data --out $(MODEL) --context none \
		--model-config tiny --max-steps $(TRAIN_STEPS)

EVAL = $(PY) jobs/eval.py --data $(OUT)/data --alfred $(ALFRED) --layouts $(LAYOUTS) --out results --resume

# The main job: data, dataset, a small offline model, distributed evaluation of RobLM, Fast Downward and the
# expert on both validation splits (local Ray), and the report. Reruns reuse what is finished.
demo: model expert
	$(EVAL) --planner roblm --checkpoint $(MODEL) --run-id $(RUN)-roblm --planner-actors 1 --simulator-actors 1
	@# two Fast Downward actors busy on the two cores; the simulator actor between their solves takes a third
	@# logical CPU (it mostly waits)
	$(EVAL) --planner fd --run-id $(RUN)-fd --planner-actors 2 --simulator-actors 1 --ray-num-cpus 3 --shard-size 16
	$(EVAL) --planner expert --run-id $(RUN)-expert
	roblm report results/$(RUN)-roblm results/$(RUN)-fd results/$(RUN)-expert --out $(OUT)

# The tests on Ray clusters first, alone (beside other tests their clusters wait on actors twice as long). Their
# drivers and actors leave a third of the two cores idle: meanwhile tests that start no cluster, no server and time
# nothing run at the lowest priority (`nice`), one torch thread. Then the others on two workers (this machine's two
# cores), each module in one worker (tests/conftest.py). Every test runs, and the command fails if any failed; the
# slowest tests of each part are listed. All share one folder for what many read (the sample prepared, a tiny model
# trained), made once.
RAY_TESTS := tests/eval/test_ray_runner.py tests/eval/test_sweep.py tests/eval/test_multinode.py
NICE_TESTS := tests/alfred tests/dataset/test_graph2nl.py tests/dataset/test_plan.py tests/sim/test_alfred_judge.py \
	tests/sim/test_check_simulator.py tests/sim/test_goals.py tests/sim/test_navigation.py tests/sim/test_reach.py \
	tests/sim/test_symbolic.py tests/env tests/eval/test_compare.py tests/test_digest.py tests/planners/test_lm.py \
	tests/planners/test_structured.py tests/test_cli.py tests/sim/test_failures.py tests/planners/test_file.py \
	tests/planners/test_answers.py tests/test_layout.py tests/dataset/test_prepare.py tests/eval/test_options.py \
	tests/test_cluster_files.py
TEST_WORKERS ?= 2
test: install
	@status=0; shared=$$(mktemp -d); export ROBLM_TEST_SHARED=$$shared ROBLM_ALFRED=$(ALFRED); \
	ROBLM_TEST_THREADS=1 nice -n 19 $(PY) -m pytest -q -p no:cacheprovider --durations=5 -m "not ray" $(NICE_TESTS) \
		> $$shared/nice.log 2>&1 & nice=$$!; trap 'kill $$nice 2>/dev/null; rm -rf $$shared' INT TERM; \
	$(PY) -m pytest -q --durations=10 -m ray $(RAY_TESTS) || status=1; \
	wait $$nice || status=1; echo "--- beside them, niced: $(NICE_TESTS)"; cat $$shared/nice.log; \
	$(PY) -m pytest -q --durations=25 -n $(TEST_WORKERS) --dist loadgroup -m "not ray" \
		$(addprefix --ignore=,$(NICE_TESTS)) || status=1; \
	rm -rf $$shared; exit $$status

# The paper's tables and figures, made again (benchmarks/paper.py): results/paper/paper.json and paper.md; resumes
# where it stopped. PAPER_MODEL=gpt2 PAPER_EPOCHS=2: the paper's own pretrained 124M model (weights and a GPU).
paper: install
	ROBLM_ALFRED=$(ALFRED) $(PY) benchmarks/paper.py --out results/paper --alfred $(ALFRED)

# Measurements, not tests (minutes each); the eval and generation benchmarks use the demo's data and model.
bench: install
	ROBLM_ALFRED=$(ALFRED) $(PY) benchmarks/prepare_bench.py
	ROBLM_ALFRED=$(ALFRED) $(PY) benchmarks/sim_bench.py
	ROBLM_ALFRED=$(ALFRED) $(PY) benchmarks/fd_bench.py
	ROBLM_ALFRED=$(ALFRED) ROBLM_DATA=$(OUT)/data ROBLM_CHECKPOINT=$(MODEL) $(PY) benchmarks/eval_bench.py
	ROBLM_DATA=$(OUT)/data $(PY) benchmarks/generation_bench.py none=$(MODEL)
