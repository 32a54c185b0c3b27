# Sourced by the other scripts: make (or reuse) the project's virtual environment in .venv with
# Python 3.12 (pyenv selects it through .python-version; arviz 1.x needs >= 3.12) and install
# bayeswl with its test extras. Reinstalls only when pyproject.toml changes.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
export PYENV_VERSION="${PYENV_VERSION:-3.12}"
PY="$(command -v python3.12 || true)"
if [ -z "$PY" ]; then
  echo "bayeswl: python3.12 not found (pyenv with .python-version 3.12, or install Python 3.12)" >&2
  exit 1
fi
stamp=".venv/.bayeswl-installed"
want="$(sha256sum pyproject.toml | cut -d' ' -f1)"
if [ ! -x .venv/bin/python ] || [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
  "$PY" -m venv .venv
  .venv/bin/python -m pip install -q --upgrade pip
  .venv/bin/python -m pip install -q -e ".[test]"
  echo "$want" > "$stamp"
fi
export PATH="$PWD/.venv/bin:$PATH"
export MPLBACKEND=Agg
