"""The tvc-cosim test suite. ``pytest -m "not integration"`` is the fast tier (no FMU build, no
Dask cluster, no full burn)."""

from pathlib import Path

#: The repository root (docs/, fmus/, cosim/ of the checkout under test).
REPO = Path(__file__).resolve().parents[1]
