PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
# the tested versions (constraints.txt, written by `make lock`); `make test-latest` empties it
CONSTRAINTS ?= constraints.txt
PYTEST_ARGS ?=

.PHONY: venv test test-latest lock demo bench lint clean browser mutate mutate-hand coverage

$(STAMP): pyproject.toml $(CONSTRAINTS)
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test]' $(if $(CONSTRAINTS),-c $(CONSTRAINTS))
	touch $(STAMP)

venv: $(STAMP)

lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks scripts

# the tuner's end-to-end test drives Debian's chromium (never a browser downloaded by playwright)
browser:
	@[ -x /usr/bin/chromium ] || { apt-get update -qq && \
	  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null; }

test: $(STAMP) browser
	$(BIN)/ruff check src tests benchmarks scripts
	$(BIN)/pytest -q $(PYTEST_ARGS)

# the same tests against the newest versions the index has today, in a venv of their own; the
# check that the installed versions equal the lock is left out (it is what differs here)
test-latest:
	$(MAKE) test VENV=.venv-latest CONSTRAINTS= PYTEST_ARGS='-m "not lock"'

# refresh constraints.txt: the newest versions, installed in a fresh venv, then written down
# (run `make test` afterwards: it reinstalls .venv with them and tests them)
lock:
	rm -rf build/lock-venv
	$(PY) -m venv build/lock-venv
	build/lock-venv/bin/pip install --quiet --upgrade pip
	build/lock-venv/bin/pip install --quiet '.[test]'
	build/lock-venv/bin/python scripts/lock.py > constraints.txt.new
	mv constraints.txt.new constraints.txt
	rm -rf build/lock-venv

# mutation testing of the physics and safety core (docs/mutation.md); outside `make test`: about
# an hour on 2 cores. MUTATE_MODULES picks modules (default: all, in order of importance),
# MUTATE_MAX the mutants sampled per module
MUTATE_MAX ?= 12
MUTATE_MODULES ?=
mutate: $(STAMP)
	nice -n 10 $(BIN)/python scripts/mutate.py --check-jit --max $(MUTATE_MAX) $(MUTATE_MODULES)

# the hand mutations of issue 24, each must fail its guarding tests
mutate-hand: $(STAMP)
	nice -n 10 $(BIN)/python scripts/hand_mutations.py

# line coverage of the physics and safety core by the tests that guard it (docs/mutation.md):
# one run with numba compiling (the Python code), one with NUMBA_DISABLE_JIT=1 on short tests
# (coverage.py cannot see inside compiled @njit functions), combined
COVERAGE_TESTS := tests/test_kernel_elementary.py tests/test_kernel_physics.py \
  tests/test_lsim_independent.py tests/test_frames_independent.py tests/test_blind_spots.py \
  tests/test_mutation_survivors.py tests/test_platform.py tests/test_metrics.py tests/test_tuning.py \
  tests/test_drive_safety.py tests/test_io_checks.py tests/test_sinacori.py tests/test_omct.py \
  tests/test_optimise.py tests/test_consistency.py
COVERAGE_NOJIT := tests/test_kernel_elementary.py tests/test_mutation_survivors.py tests/test_drive_safety.py \
  tests/test_blind_spots.py::test_stroke_overrun_is_flagged_and_timed \
  --deselect tests/test_kernel_elementary.py::test_asin_matches_libm_on_its_domain
COVERAGE_CORE := */cuetune/frames.py,*/cuetune/perception.py,*/cuetune/washout.py,\
*/cuetune/kernel.py,*/cuetune/platform.py,*/cuetune/metrics.py,*/cuetune/tuning.py,\
*/cuetune/criteria/*.py,*/cuetune/drive/safety.py,*/cuetune/io/checks.py
coverage: $(STAMP)
	rm -rf build/coverage && mkdir -p build/coverage
	COVERAGE_FILE=build/coverage/cov nice -n 10 $(BIN)/coverage run -p -m pytest -q \
	  -p no:cacheprovider $(COVERAGE_TESTS)
	COVERAGE_FILE=build/coverage/cov NUMBA_DISABLE_JIT=1 nice -n 10 $(BIN)/coverage run -p \
	  -m pytest -q -p no:cacheprovider $(COVERAGE_NOJIT)
	COVERAGE_FILE=build/coverage/cov $(BIN)/coverage combine -q build/coverage
	COVERAGE_FILE=build/coverage/cov $(BIN)/coverage report --include='$(COVERAGE_CORE)'

demo: $(STAMP)
	$(BIN)/cuetune demo --phase all

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_evaluate.py

clean:
	rm -rf $(VENV) .venv-latest build *.egg-info src/*.egg-info .pytest_cache
