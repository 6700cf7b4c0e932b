# roblm: the two quick-start commands are `make demo` and `make test`.
PY ?= python3
ALFRED ?= $(or $(ROBLM_ALFRED),../shared/alfred)
LAYOUTS ?= $(or $(ROBLM_LAYOUTS),$(ALFRED)/layouts)
RUN ?= demo
OUT ?= results/$(RUN)

.PHONY: install demo prepare expert test bench
install:
	$(PY) -m pip install -q torch==2.13.0
	$(PY) -m pip install -q -e '.[test]'

prepare: install
	roblm prepare --alfred $(ALFRED) --layouts $(LAYOUTS) --out $(OUT)/data --summary-json $(OUT)/prepare.json

expert: install
	roblm simulate --planner expert --alfred $(ALFRED) --layouts $(LAYOUTS) --out $(OUT)/expert \
		--summary-json $(OUT)/expert.json

demo: prepare expert

test: install
	ROBLM_ALFRED=$(ALFRED) $(PY) -m pytest -q

bench: install
	ROBLM_ALFRED=$(ALFRED) $(PY) benchmarks/prepare_bench.py
	ROBLM_ALFRED=$(ALFRED) $(PY) benchmarks/sim_bench.py
