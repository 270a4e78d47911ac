# Two entry points on a fresh clone (see README): `make demo` and `make test`.
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
PY := .venv/bin/python

.PHONY: setup demo test lint bench

setup:
	bash scripts/setup.sh

demo: setup
	$(PY) -m rotor_sim.cli demo

test: setup lint
	$(PY) -m pytest

lint: setup
	$(PY) -m ruff check .

bench: setup
	$(PY) benchmarks/realtime.py
