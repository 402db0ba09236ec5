# Two commands for a new machine: `make demo` and `make test`. Both create .venv and install
# everything the project needs (Debian packages included) on first use.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
OUT    ?= outputs/demo
# torch must be installed before sentence-transformers, or pip pulls a multi-GB CUDA build.
TORCH_SPEC ?= torch==2.13.0

.PHONY: demo test bench system-deps venv clean

system-deps:
	@$(PYTHON) scripts/ensure_system_deps.py

$(VENV)/.installed: pyproject.toml
	@$(MAKE) --no-print-directory system-deps
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q "$(TORCH_SPEC)"
	$(BIN)/pip install -q -e ".[dev]"
	@touch $@

venv: $(VENV)/.installed

demo: venv
	$(BIN)/metanav demo --out $(OUT)

test: venv
	$(BIN)/python -m pytest -q

bench: venv
	$(BIN)/python bench/run_all.py

clean:
	rm -rf $(VENV) outputs
