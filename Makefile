# The two commands of the README:
#   make train   - create .venv on first use, then train GSRL's default run on PointMaze-U
#                  (20k env steps: a few minutes on 2 cores)
#   make test    - create .venv on first use, then run the test suite (slow tests excluded)
# Both are idempotent: the venv is rebuilt only when pyproject.toml changes (or EXTRAS does).
# EXTRAS=dev,mujoco adds the MuJoCo tasks (AntMaze, FetchPush) and their tests, and video the
# mp4 writer of `gsrl eval --video`, and ray the Ray backend (`gsrl compare --backend ray`):
#   make test EXTRAS=dev,mujoco,video,ray   (what CI runs, .ci/run)

PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
# torch is pinned in the same pip call as the package: an unpinned torch pulls a CUDA build.
TORCH  := torch==2.13.0
EXTRAS ?= dev
# one stamp per extras set, so `make test EXTRAS=dev,mujoco` installs the extra into an
# existing venv instead of silently skipping the MuJoCo tests
STAMP  := $(VENV)/.gsrl-installed-$(EXTRAS)
ARGS   ?=
# the suite runs on this many pytest-xdist workers, one test file per worker at a time
# (module fixtures are built once); TEST_WORKERS=0 runs it in this process
TEST_WORKERS ?= 2

.PHONY: setup train test test-slow lint bench clean-venv

setup: $(STAMP)

$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -e ".[$(EXTRAS)]" "$(TORCH)"
	@touch $(STAMP)

train: $(STAMP)
	$(BIN)/gsrl train --env PointMaze-U --steps 20000 $(ARGS)

# pytest exit code 5 ("no tests collected") is turned into a loud failure, never a pass.
test: $(STAMP)
	@$(BIN)/python -m pytest -n $(TEST_WORKERS) --dist loadfile $(ARGS); rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "make test: pytest collected no tests - failing" >&2; exit 1; fi; \
	exit $$rc

test-slow: $(STAMP)
	$(BIN)/python -m pytest -m slow $(ARGS)

lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/mypy

bench: $(STAMP)
	$(BIN)/python benchmarks/throughput.py $(ARGS)

clean-venv:
	rm -rf $(VENV)
