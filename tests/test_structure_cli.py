"""`flexdyn modes` and `flexdyn static` on structure files, called through main([...])."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from flexdyn.cli.main import main

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_modes_prints_frequencies_and_writes_plots(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "modes"
    assert main(["modes", str(EXAMPLES / "cantilever.toml"), "--n", "3", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "f [Hz]" in text and "m_eff,y [%]" in text
    summary = json.loads((out / "summary.json").read_text())
    f1 = summary["frequencies_hz"][0]
    # closed form with tip mass (Rayleigh-type check, bounded): between the bare cantilever and
    # the massless-beam spring-mass estimate
    I = math.pi * (0.0167**4 - 0.0133**4) / 4
    A = math.pi * (0.0167**2 - 0.0133**2)
    EI, m_beam, L = 200e9 * I, 7850 * A * 0.661, 0.661
    bare = 1.8751**2 * math.sqrt(EI / (m_beam / L * L**4)) / (2 * math.pi)
    lumped = math.sqrt(3 * EI / L**3 / (0.25 + 0.2357 * m_beam)) / (2 * math.pi)
    assert f1 < bare and f1 == pytest.approx(lumped, rel=0.01)
    for i in (1, 2, 3):
        assert (out / f"mode_{i:02d}.png").stat().st_size > 1000
    assert (out / "frequencies.csv").read_text().startswith("mode,frequency [Hz]")


def test_modes_3d(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "portal"
    assert main(["modes", str(EXAMPLES / "portal_frame.toml"), "--n", "2", "--out", str(out)]) == 0
    assert "m_eff,z [%]" in capsys.readouterr().out
    assert (out / "mode_02.png").exists()


def test_static_prints_deflection_and_stress(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["static", str(EXAMPLES / "cantilever.toml"), "--out", str(tmp_path / "s")]) == 0
    text = capsys.readouterr().out
    I = math.pi * (0.0167**4 - 0.0133**4) / 4
    assert f"{-100 * 0.661**3 / (3 * 200e9 * I):.5g}" in text  # tip deflection P L^3 / (3 E I)
    assert f"{100 * 0.661 * 0.0167 / I / 1e6:.5g}" in text  # root stress M c / I in MPa
    assert json.loads((tmp_path / "s" / "summary.json").read_text())["members"][0]["member"] == "link"


def test_bad_file_is_one_clear_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("[points]\na = [0, 0]]\n")
    assert main(["modes", str(bad), "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "flexdyn modes: error:" in err and "TOML syntax error" in err and "line 2" in err
    assert not (tmp_path / "x").exists()
    assert main(["static", str(tmp_path / "missing.toml")]) == 2


def test_mechanism_file_is_refused_by_static(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    mech = tmp_path / "m.toml"
    mech.write_text("[mechanism]\nname = 'x'\n[bodies.a]\n")
    assert main(["static", str(mech)]) == 2
    assert "describes a mechanism" in capsys.readouterr().err
