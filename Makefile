# Two commands do all the set-up: `make demo` and `make test`. Both create .venv with the pinned
# stack when it is missing (or when pyproject.toml changed) and install nothing on a second call.
PYTHON ?= python3.11
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: demo test test-integration lint venv reference-data

venv: $(STAMP)

$(STAMP): pyproject.toml
	@command -v $(PYTHON) >/dev/null 2>&1 || { echo "need $(PYTHON) (Python 3.11)"; exit 1; }
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	# torch first, pinned: a bare resolve would fetch a multi-GB CUDA build.
	$(PY) -m pip install --quiet --no-compile torch==2.13.0
	$(PY) -m pip install --quiet --no-compile -e '.[dev]'
	# pip compiles bytecode one file at a time; this does it on every core in half the time. A
	# file that does not compile (some packages ship templates) only costs its import time: ignored.
	$(PY) -m compileall -q -j 0 $$($(PY) -c "import sysconfig; print(sysconfig.get_paths()['purelib'])") > /dev/null 2>&1 || true
	touch $(STAMP)

# The demo writes under runs/ (ignored by git), so it never rewrites the committed results/novel/.
demo: $(STAMP)
	$(PY) -m harness run scenarios/demo.yaml --workers 2 --out runs/demo

# The suite runs on every core (at most 4 workers); a test file stays on one worker, and the files
# that share a session run name one group (tests/conftest.py), so nothing is simulated twice.
test: $(STAMP)
	$(PY) -m pytest -q -n auto --maxprocesses 4 --dist loadgroup -m "not integration"

# The slow end-to-end tier (tests marked integration: compiled training, the device script, concurrent
# caches, tiny learning-curve and train-set runs, plugins); CI runs it after `make test`.
test-integration: $(STAMP)
	$(PY) -m pytest -q -n auto --maxprocesses 4 --dist loadgroup -m integration

# The long pole of the reference results: collects whatever is missing of the six reference
# datasets under data/reference/, resuming from the committed shards (hours; see its README).
reference-data: $(STAMP)
	$(PY) -m harness reference-data

lint: $(STAMP)
	$(VENV)/bin/ruff check .
