# uamlit: `make book` sets up .venv (when missing) and builds the whole book; `make test` runs the tests;
# `make results` recomputes the result tables the chapters read.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
# The locked environment: every package `make book` and `make test` install, with its exact version and
# the sha256 hashes of all its files (written by `make lock` from pyproject.toml + the dev extra).
LOCK   := requirements.lock
# `make lock` runs the lock tool from its own throwaway venv (git-ignored), so it is no project dependency.
LOCKENV := .lockenv
LOCKTOOL := uv==0.13.15
# The lock is resolved for CPython 3.11 on Linux (its pins have x86_64 and aarch64 manylinux_2_28 wheels);
# 3.11.5 is the oldest 3.11 the pins accept (soupsieve 4.1.5). `make lock LOCKFLAGS=--upgrade` moves every
# pin to the newest release; without it the pins already in $(LOCK) are kept wherever pyproject allows.
LOCK_PYTHON   := 3.11.5
LOCK_PLATFORM := x86_64-manylinux_2_28
LOCKFLAGS ?=
# The building file: the embedded data/buildings/nyc_tall_buildings.parquet unless overridden with
# `make book UAMLIT_BUILDINGS=/path/to/file` (or UAMLIT_BUILDINGS in the environment).
ifdef UAMLIT_BUILDINGS
export UAMLIT_BUILDINGS
endif

.PHONY: setup lock book notebooks results test test-all test-lib bench clean

# Install exactly the lock (pip first, then everything with --require-hashes and no resolver), then uamlit
# itself, editable, with the lock's setuptools (no build isolation: nothing unpinned is downloaded).
$(STAMP): pyproject.toml $(LOCK)
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	awk '/^pip==/{p=1} p{print} p&&!/\\$$/{exit}' $(LOCK) > $(VENV)/pip.lock
	$(BIN)/python -m pip install -q --require-hashes --no-deps -r $(VENV)/pip.lock
	$(BIN)/python -m pip install -q --require-hashes --no-deps -r $(LOCK)
	$(BIN)/python -m pip install -q --no-deps --no-build-isolation -e .
	$(BIN)/python -m pip check
	$(BIN)/python -m ipykernel install --sys-prefix --name python3 >/dev/null
	touch $(STAMP)

setup: $(STAMP)

# Regenerate $(LOCK) from pyproject.toml (dependencies + the dev extra, not bench) and the build tools
# (pip and pyproject's [build-system] requires), with the hashes of every file of each pinned version.
lock:
	test -x $(LOCKENV)/bin/uv || { $(PYTHON) -m venv $(LOCKENV) && $(LOCKENV)/bin/python -m pip install -q "$(LOCKTOOL)"; }
	$(LOCKENV)/bin/python -c 'import tomllib; r = tomllib.load(open("pyproject.toml", "rb"))["build-system"]["requires"]; print("\n".join(["pip", *r]))' > $(LOCKENV)/build-tools.in
	rm -f $(LOCKENV)/$(LOCK) && { test ! -f $(LOCK) || cp $(LOCK) $(LOCKENV)/$(LOCK); }
	$(LOCKENV)/bin/uv pip compile -q pyproject.toml $(LOCKENV)/build-tools.in --extra dev --generate-hashes \
	  --python-version $(LOCK_PYTHON) --python-platform $(LOCK_PLATFORM) --custom-compile-command "make lock" \
	  $(LOCKFLAGS) -o $(LOCKENV)/$(LOCK)
	@n=$$(grep -c '^[a-zA-Z0-9]' $(LOCKENV)/$(LOCK)); if cmp -s $(LOCKENV)/$(LOCK) $(LOCK); then \
	  echo "make lock: $(LOCK) unchanged ($$n packages with hashes)"; else cp $(LOCKENV)/$(LOCK) $(LOCK); \
	  echo "make lock: $(LOCK) rewritten ($$n packages with hashes): re-run make book and commit it with the chapters and results it changes"; fi

# The book: every chapter executed by papermill (they read the committed result tables), then the HTML.
book: $(STAMP)
	$(BIN)/uamlit book

# Recompute the committed result tables of data/results/ (Table III, the stages, chapter 4's and 7's
# studies; each rewritten only when a result changed). `make results PROTOCOLS=1` adds chapter 6's protocols.
results: $(STAMP)
	$(BIN)/uamlit results $(if $(PROTOCOLS),--protocols,)

notebooks: $(STAMP)
	$(BIN)/uamlit book --no-html

# Tier 1: the library tests not marked slow and the notebooks (nbval; all cells of a notebook on one worker).
test: $(STAMP)
	$(BIN)/python -m pytest tests -m "not slow" -n 2 --dist loadfile --nbval notebooks --nbval-sanitize-with notebooks/sanitize.cfg -p no:cacheprovider

# Tier 2: the tests marked slow.
test-all: $(STAMP)
	$(BIN)/python -m pytest tests -m slow -n 2 --dist loadfile -p no:cacheprovider

test-lib: $(STAMP)
	$(BIN)/python -m pytest tests -p no:cacheprovider

bench: $(STAMP)
	for f in benchmarks/bench_*.py; do echo "== $$f"; $(BIN)/python $$f || exit 1; done

clean:
	rm -rf book/_build _out
