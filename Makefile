# uamlit: `make book` sets up .venv (when missing) and builds the whole book; `make test` runs the tests.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
# The building file: the embedded data/buildings/nyc_tall_buildings.parquet unless overridden with
# `make book UAMLIT_BUILDINGS=/path/to/file` (or UAMLIT_BUILDINGS in the environment).
ifdef UAMLIT_BUILDINGS
export UAMLIT_BUILDINGS
endif

.PHONY: setup book notebooks test test-lib bench clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e ".[dev]"
	$(BIN)/python -m ipykernel install --sys-prefix --name python3 >/dev/null
	touch $(STAMP)

setup: $(STAMP)

book: $(STAMP)
	$(BIN)/uamlit book

notebooks: $(STAMP)
	$(BIN)/uamlit book --no-html

test: $(STAMP)
	$(BIN)/python -m pytest tests --nbval notebooks --nbval-sanitize-with notebooks/sanitize.cfg -p no:cacheprovider

test-lib: $(STAMP)
	$(BIN)/python -m pytest tests -p no:cacheprovider

bench: $(STAMP)
	for f in benchmarks/bench_*.py; do echo "== $$f"; $(BIN)/python $$f || exit 1; done

clean:
	rm -rf book/_build _out
