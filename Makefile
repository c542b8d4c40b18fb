# skyscan: `make demo` and `make test` work on a fresh machine (they create .venv themselves).
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.skyscan-installed
DEMO   ?= data/quick

.PHONY: install demo test perf clean

install: $(STAMP)

# torch first, from the pin: a floating torch requirement would pull a multi-GB CUDA build.
$(STAMP): pyproject.toml constraints.txt
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -c constraints.txt torch==2.13.0
	$(BIN)/python -m pip install -q -c constraints.txt -e '.[test]'
	@touch $@

test: install
	$(BIN)/python -m pytest -q

demo: install
	$(BIN)/skyscan generate quick --out $(DEMO) --overwrite
	$(BIN)/skyscan validate $(DEMO) --checksums
	$(BIN)/skyscan info $(DEMO)

perf: install
	$(BIN)/skyscan perf io
	$(BIN)/skyscan perf generate

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache
