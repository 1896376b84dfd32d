# The two commands of the README, and a few more. Each bootstraps what is missing first
# (tools/bootstrap.sh: .venv with the pinned ROS 2 wheels, then the colcon build of the
# interface package and this package into install/) and is quick when nothing changed.

SHELL := /bin/bash
PYTHON ?= python3
ENV := tools/env.sh
SCENARIO ?= ebf_sinusoid
OUT ?= runs
PYTEST_ARGS ?=
# pytest-xdist: one worker per CPU, each test file on one worker (its module fixtures run once)
PYTEST_WORKERS ?= auto
XDIST := -n $(PYTEST_WORKERS) --dist loadfile

.PHONY: setup run test test-unit test-integration reproduce convergence robustness compare bench clean distclean

setup:
	@PYTHON=$(PYTHON) bash tools/bootstrap.sh

## make run: the default scenario (the EBF sinusoid experiment) end to end on a real ROS 2
## graph, fast mode, recorded to MCAP, with its summary and report.
run: setup
	@$(ENV) python -m ebf_identifier run $(SCENARIO) --mode fast --out $(OUT)

## make test: the whole suite (unit, and integration on real rclpy graphs), one worker per CPU
## (PYTEST_WORKERS=0: in this process, one test after the other).
test: setup
	@$(ENV) python -m pytest tests $(XDIST) $(PYTEST_ARGS)

test-unit: setup
	@$(ENV) python -m pytest tests/unit $(XDIST) $(PYTEST_ARGS)

test-integration: setup
	@$(ENV) python -m pytest tests/integration $(XDIST) $(PYTEST_ARGS)

## make reproduce: every thesis experiment in config/, reports and docs/reproduction.md.
reproduce: setup
	@$(ENV) python -m ebf_identifier reproduce --out $(OUT)/reproduce --doc docs/reproduction.md

## make convergence: the convergence study behind docs/reproduction.md's tolerance (every
## scenario's joint system by scipy's Radau at rtol 1e-10, HPCG at several tolerances; about
## 30 min on a shared 2-core machine): writes config/claims/convergence.yaml, which
## make reproduce reads.
convergence: setup
	@$(ENV) python tools/convergence_study.py

## make robustness: the noise experiment of the adaptive laws and docs/robustness.md (2 processes,
## 5 to 30 min: about 10 min of CPU time per process).
robustness: setup
	@$(ENV) python -m ebf_identifier robustness --out $(OUT)/robustness --doc docs/robustness.md

## make compare: every estimator (lyapunov, rls, kalman, gradient) on every thesis scenario and
## its noisy variants, on the same samples; docs/comparison.md and its figures.
compare: setup
	@$(ENV) python -m ebf_identifier compare --out $(OUT)/compare --doc docs/comparison.md

## make bench: the benchmarks in bench/ (ratios against baselines measured in the same run).
bench: setup
	@for b in bench/bench_*.py; do echo "== $$b"; $(ENV) python $$b || exit 1; done

clean:
	rm -rf build install log $(OUT) .pytest_cache

distclean: clean
	rm -rf .venv
