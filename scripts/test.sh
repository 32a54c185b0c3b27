#!/usr/bin/env bash
# Lint, format check, then the default test suite (slow statistical runs are excluded: -m slow).
source "$(dirname "$0")/env.sh"
ruff check .
ruff format --check .
exec python -m pytest -q "$@"
