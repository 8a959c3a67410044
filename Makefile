# Two commands do everything from a bare machine:  make demo  and  make test.
# GPU users: make TORCH_SPEC="torch==2.13.0 --index-url <your CUDA index>" demo
PYTHON      ?= python3.11
VENV        ?= .venv
TORCH_SPEC  ?= torch==2.13.0
EXTRAS      ?= render,smplx,cluster,wild,dev
DEMO_OUT    ?= out/demo
PY          := $(VENV)/bin/python
STAMP       := $(VENV)/.installed

.PHONY: venv demo lint test test-fast test-all bench figures clean

venv: $(STAMP)

# Re-installs only when pyproject.toml changes (a second run is instant).
$(STAMP): pyproject.toml
	@command -v $(PYTHON) >/dev/null || { echo "error: $(PYTHON) not found (bpy 5.0.1 needs Python 3.11 exactly)"; exit 1; }
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q $(TORCH_SPEC) "numpy<2"
	$(PY) -m pip install -q -e ".[$(EXTRAS)]"
	touch $(STAMP)

demo: $(STAMP)
	$(PY) -m blade.demo --out $(DEMO_OUT)

# Unused imports and variables, undefined names, import order (ruff; rules in pyproject.toml).
lint: $(STAMP)
	$(PY) -m ruff check .

# One test process more than the cores, up to 4 (pytest-xdist): the tests wait on their
# subprocesses part of the time, and the extra process fills it. The Ray tests share one.
# (The system Python counts the cores: the venv may not exist yet when make reads this.)
TEST_WORKERS ?= $(shell $(PYTHON) -c "import os; n = len(os.sched_getaffinity(0)) if hasattr(os, 'sched_getaffinity') else os.cpu_count(); print(min(4, (n or 1) + 1))" 2>/dev/null || echo 2)
test: lint
	$(PY) -m pytest -q -n $(TEST_WORKERS) --dist loadgroup

# No Blender renders, no slow checks: the quick loop while editing.
test-fast: $(STAMP)
	$(PY) -m pytest -q -m "not render and not slow"

test-all: $(STAMP)
	$(PY) -m pytest -q -m ""

bench: $(STAMP)
	$(PY) -m benchmarks.run_all

# Every picture in docs/img from the current code (renders its own small data into out/figures).
figures: $(STAMP)
	$(PY) tools/make_figures.py --out docs/img --work out/figures

clean:
	rm -rf out runs .pytest_cache
