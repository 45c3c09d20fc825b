# wavecouple: `make run` and `make test` create .venv when missing, install, then run / test.
PY      ?= python3
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed
SCENE   ?= configs/demo.toml
OUT     ?= out/demo
# `make run` runs the short demo (configs/demo.toml: case A shortened, the wave reaches the
# SPH wall and reflects); `make run SCENE=configs/flat_bottom.toml OUT=out/flat_bottom` runs
# the paper's case A (20 s, about 40 min on 2 cores). RUN_SET adds --set overrides.
RUN_SET ?=
# `make test` runs the suite on TEST_WORKERS pytest-xdist workers (each numba on one thread
# unless NUMBA_NUM_THREADS is set: tests/conftest.py).
TEST_WORKERS ?= 2

.PHONY: run test bench lint gen docs clean

# the packages come from PyPI through uv (itself from PyPI), which fetches and unpacks them
# side by side: much faster than pip for the same versions (docs/results.md §0); pip takes
# over where uv cannot (uv reads no pip.conf, e.g. a proxy's certificate set there)
$(BIN)/python:
	$(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): $(BIN)/python pyproject.toml
	bash scripts/install_system_deps.sh
	$(BIN)/python -m uv --version > /dev/null 2>&1 || $(BIN)/python -m pip install --quiet uv
	$(BIN)/python -m uv pip install --quiet --compile-bytecode --python $(BIN)/python \
		-e '.[dev]' || $(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

install: $(STAMP)

run: $(STAMP)
	$(BIN)/wavecouple run $(SCENE) --out $(OUT) $(RUN_SET)
	$(BIN)/wavecouple plot $(OUT)

test: $(STAMP)
	$(BIN)/wavecouple gen --check
	$(BIN)/wavecouple scene-keys --check
	$(BIN)/ruff check .
	@# compile the common kernels once into numba's cache (a 1 s demo run, both services at
	@# once) rather than in every xdist worker at the same time
	@d=$$(mktemp -d) && $(BIN)/wavecouple run $(SCENE) --out $$d/warm --set scene.duration=1.0 \
		> $$d/log 2>&1 || { cat $$d/log; rm -rf $$d; exit 1; }; rm -rf $$d
	$(BIN)/python -m pytest -q -n $(TEST_WORKERS) --dist loadgroup

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_rpc.py

lint: $(STAMP)
	$(BIN)/ruff check .

gen: $(STAMP)
	$(BIN)/wavecouple gen

docs: $(STAMP)
	$(BIN)/wavecouple scene-keys

clean:
	rm -rf $(VENV) out .pytest_cache
