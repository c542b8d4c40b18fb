# skyscan: `make demo` and `make test` work on a fresh machine (they create .venv themselves).
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.skyscan-installed
RESULTS ?= results/quick

.PHONY: install demo test perf clean

install: $(STAMP)

# torch first, from the pin: a floating torch requirement would pull a multi-GB CUDA build.
$(STAMP): pyproject.toml constraints.txt examples/skyscan-grid-plugin/pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -c constraints.txt torch==2.13.0
	$(BIN)/python -m pip install -q -c constraints.txt -e '.[test]'
	$(BIN)/python -m pip install -q --no-deps -e examples/skyscan-grid-plugin
	@touch $@

test: install
	$(BIN)/python -m pytest -q

# The quick suite end to end: generate (or reuse) the data, fit and run every registered method,
# evaluate, and print the leaderboard and the path of its page. Rerunning resumes.
demo: install
	$(BIN)/skyscan bench quick --out $(RESULTS) --data-dir data
	$(BIN)/skyscan leaderboard $(RESULTS) --out $(RESULTS)/leaderboard

perf: install
	$(BIN)/skyscan perf io
	$(BIN)/skyscan perf generate

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache
