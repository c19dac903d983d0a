"""The pint registry keeps its parsed definitions in the user's cache folder, and still works
where that folder cannot be used (here: the cache home is a file)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"
PROBE = "from flexdyn.units import to_si; print(to_si('3 mm', 'length', field='probe'))"


def _probe(env_extra: dict[str, str]) -> str:
    env = dict(os.environ, PYTHONPATH=str(SRC), **env_extra)
    out = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    return out.stdout.strip()


def test_registry_with_a_cache_folder_and_without(tmp_path: Path) -> None:
    cache = tmp_path / "cache"
    cache.mkdir()
    first = _probe({"XDG_CACHE_HOME": str(cache)})
    assert any(cache.rglob("*")), "pint wrote no cache"
    again = _probe({"XDG_CACHE_HOME": str(cache)})  # from the cache
    blocked = tmp_path / "a_file"
    blocked.write_text("not a folder")
    without = _probe({"XDG_CACHE_HOME": str(blocked)})
    assert float(first) == float(again) == float(without) == 0.003
