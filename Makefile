# The README's two commands. Each does its own set-up (see scripts/setup.sh).
.PHONY: report test setup clean-cache

report:
	@scripts/setup.sh
	.venv/bin/lighting-compare report

test:
	@scripts/setup.sh --test
	.venv/bin/ruff check compare tests benchmarks scripts
	.venv/bin/ruff format --check compare tests benchmarks scripts
	.venv/bin/mypy
	.venv/bin/python -m pytest

setup:
	@scripts/setup.sh --test

clean-cache:
	.venv/bin/lighting-compare cache clear
