# Two commands for a fresh machine: `make serve` and `make test`.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
PORT   ?= 5006

.PHONY: serve test fuzz lint bench chromium clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[test]'
	touch $(STAMP)

# Debian's chromium for the browser tests (never a downloaded browser).
chromium:
	@if [ ! -x /usr/bin/chromium ]; then \
	  SUDO=$$( [ "$$(id -u)" = 0 ] || echo sudo ); \
	  $$SUDO apt-get update -q && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -q chromium; \
	fi

serve: $(STAMP)
	$(BIN)/panel serve app.py --port $(PORT) --setup rail_dyn/dashboard/warm_cache.py

lint: $(STAMP)
	$(BIN)/ruff check rail_dyn tests benchmarks app.py

test: $(STAMP) chromium lint
	$(BIN)/python -m pytest -q

# Property-based tests with the long example budgets (tests/property/fuzz_settings.py):
# >= 10 000 examples over the parse/validate paths and 30 random soil profiles solved (each
# profile builds a soil table: minutes in all, so no per-test timeout).
fuzz: $(STAMP)
	RAIL_DYN_FUZZ=long $(BIN)/python -m pytest -q -m fuzz tests/property -o timeout=0 \
	  --hypothesis-show-statistics

bench: $(STAMP)
	for b in benchmarks/bench_*.py; do echo "== $$b"; $(BIN)/python $$b || exit 1; done

clean:
	rm -rf $(VENV) .pytest_cache
