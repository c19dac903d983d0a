"""The front door: `flexdyn.load` -> `flexdyn.simulate` -> `SimulationResult.to_dataframe`, the
typed options and `flexdyn.modes`, for every model kind."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import flexdyn
from flexdyn.errors import ModelError
from flexdyn.model.fields import load_toml

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

# (file, case, method, reduced-resolution options): every method each example supports
RUNS = [
    ("fourbar.toml", "run", "rigid", {}),
    ("fourbar.toml", "run", "ked", {"n_segments": 20}),
    ("fourbar.toml", "run", "nonlinear", {"substeps": 5}),
    ("hydraulic_boom.toml", "lifting", "rigid", {}),
    ("hydraulic_boom.toml", "lifting", "ked", {}),
    ("hydraulic_boom.toml", "lifting", "nonlinear", {"substeps": 2}),
    ("percussion_arm.toml", None, "rigid", {}),
    ("percussion_arm.toml", None, "nonlinear", {"dt": 2e-3}),
    ("single_link.toml", "quick", "nonlinear", {}),
]


@pytest.fixture(scope="module")
def results() -> dict[tuple[str, str], flexdyn.SimulationResult]:
    out = {}
    for file, case, method, options in RUNS:
        out[(file, method)] = flexdyn.simulate(flexdyn.load(EXAMPLES / file), case=case, method=method,
                                               progress=False, **options)
    return out


@pytest.mark.parametrize(("file", "case", "method", "options"), RUNS)
def test_every_example_and_method_gives_one_result_type_and_a_dataframe(results, file, case, method, options):
    res = results[(file, method)]
    assert type(res) is flexdyn.SimulationResult and res.method == method
    df = res.to_dataframe()
    assert isinstance(df, pd.DataFrame) and df.index.name == "time"
    assert np.array_equal(df.index.to_numpy(), res.time) and len(df) == len(res.time) > 2
    # every vector signal becomes one column per component, each with its unit
    point = res.names("point")[0]
    dim = res[f"point:{point}"].shape[1]
    for axis in "xyz"[:dim]:
        column = f"point:{point}_{axis}"
        assert np.array_equal(df[column].to_numpy(), res[f"point:{point}"][:, "xyz".index(axis)])
        assert df.attrs["units"][column] == "m"
    assert df.attrs["units"]["time"] == "s" and df.attrs["method"] == method
    assert res.meta["case"] == flexdyn.load(EXAMPLES / file).case_name(case)
    assert np.all(np.isfinite(df.to_numpy()))


@pytest.mark.parametrize("file", ["fourbar.toml", "hydraulic_boom.toml"])
def test_flexible_methods_measure_from_the_rigid_methods_path(results, file):
    # KED and the nonlinear method report the rigid path they deviate from: it must be the rigid
    # method's own path (the same kinematics on the same grid), to round-off of the position
    # solver (tolerance 1e-11 L, L ~ 1 m)
    rigid = results[(file, "rigid")]
    for method in ("ked", "nonlinear"):
        res = results[(file, method)]
        assert np.allclose(res.time, rigid.time, rtol=0, atol=1e-12)
        for p in res.names("rigid_point"):
            assert np.abs(res[f"rigid_point:{p}"] - rigid[f"point:{p}"]).max() < 1e-9


def test_serial_arm_nonlinear_run_follows_the_prescribed_joint_laws(results):
    # the flexible arm's joints are driven by prescribed angles: the nonlinear joint angles are
    # the rigid run's laws, to the constraint tolerance (newton_tol 1e-8 rad on each DOF)
    rigid, flex = results[("percussion_arm.toml", "rigid")], results[("percussion_arm.toml", "nonlinear")]
    for joint in flex.names("joint_angle"):
        law = np.interp(flex.time, rigid.time, rigid[f"joint_angle:{joint}"])
        # the rigid samples are interpolated linearly at 1 ms spacing: |q''| <= 3e3 rad/s^2 on
        # the shoulder law -> interpolation error q'' h^2 / 8 <= 4e-4 rad
        assert np.abs(flex[f"joint_angle:{joint}"] - law).max() < 1e-3
    assert flex.meta["dt_s"] == 2e-3


def test_load_dict_equals_load():
    path = EXAMPLES / "hydraulic_boom.toml"
    a = flexdyn.load(path)
    b = flexdyn.load_dict(load_toml(path), source=str(path))
    assert a.kind == b.kind == "mechanism" and a.cases == b.cases == ("lifting", "holding")
    assert np.array_equal(flexdyn.simulate(a, "holding", progress=False)["point:T"],
                          flexdyn.simulate(b, "holding", progress=False)["point:T"])


def test_model_kinds_and_cases():
    kinds = {f: flexdyn.load(EXAMPLES / f) for f in ("fourbar.toml", "percussion_arm.toml", "single_link.toml",
                                                       "portal_frame.toml")}
    assert [m.kind for m in kinds.values()] == ["mechanism", "serial_arm", "flexible_system", "structure"]
    assert kinds["single_link.toml"].cases == ("default", "quick")
    assert kinds["single_link.toml"].case_name(None) == "default"
    assert kinds["portal_frame.toml"].methods == ()


def test_unknown_option_suggests_the_right_name():
    model = flexdyn.load(EXAMPLES / "fourbar.toml")
    with pytest.raises(ModelError, match=r"unknown option 'rho_infinity'; did you mean rho_inf"):
        flexdyn.simulate(model, method="nonlinear", progress=False, rho_infinity=0.5)


@pytest.mark.parametrize(("method", "options", "message"), [
    ("nonlinear", {"rho_inf": 1.5}, r"option rho_inf = 1.5 \(spectral radius\) must lie in \[0, 1\]"),
    ("nonlinear", {"dt": -1e-3}, r"option dt = -0.001 s must be greater than 0"),
    ("nonlinear", {"substeps": 2.5}, r"option substeps = 2.5 steps per output step must be an integer"),
    ("nonlinear", {"newton_tol": float("nan")}, r"option newton_tol = nan \(relative\) must be finite"),
    ("ked", {"damping_ratio": 1.0}, r"option damping_ratio = 1.0 must lie in \[0, 1\)"),
    ("ked", {"solver": "euler"}, r"option solver = 'euler' must be one of 'modal', 'newmark'"),
    ("ked", {"substeps": 5}, r"substeps = 5 applies to the newmark solver"),
    ("rigid", {"n_samples": 2}, r"option n_samples = 2 samples must be at least 3"),
])
def test_bad_options_name_option_value_unit_and_rule(method, options, message):
    with pytest.raises(ModelError, match=message):
        flexdyn.simulate(flexdyn.load(EXAMPLES / "fourbar.toml"), method=method, progress=False, **options)


def test_the_engines_take_the_same_options_as_the_front_door():
    # the 2D/3D dispatcher maps its keywords onto NonlinearOptions too: a misspelt one is caught,
    # and the 3D-only ones (lambda_tol, reuse_steps) reach the 3D integrator
    from flexdyn.nonlinear.simulate import simulate

    arm = flexdyn.load(EXAMPLES / "percussion_arm.toml")
    from flexdyn.nonlinear.serial_arm import build_flexible_model

    chain = build_flexible_model(arm.description, arm.flexible)
    with pytest.raises(ModelError, match="unknown option 'newton_tolerance'; did you mean newton_tol"):
        simulate(chain, t_end=0.01, dt=2e-3, newton_tolerance=1e-9)
    every_step = simulate(chain, t_end=0.02, dt=2e-3, reuse_steps=1, lambda_tol=1e-6)
    reused = simulate(chain, t_end=0.02, dt=2e-3)
    # reuse_steps = 1 refreshes the iteration matrix at every step; the default keeps it longer
    assert every_step.stats.factorizations == every_step.stats.steps > reused.stats.factorizations
    # both converge to the Newton tolerance (1e-8 of the beam length, 0.42 m) -> 1e-7 m
    assert np.abs(every_step["point:tip"] - reused["point:tip"]).max() < 1e-7


def test_2d_models_refuse_lambda_tol_and_honour_reuse_steps():
    # lambda_tol is the 3D Newton's multiplier test; the 2D Newton has none, so a value is refused
    # (for mechanisms and 2D [system] files alike) instead of being silently ignored
    with pytest.raises(ModelError, match=r"option lambda_tol = 1e-06 \(relative\) applies to 3D models only"):
        flexdyn.simulate(flexdyn.load(EXAMPLES / "fourbar.toml"), method="nonlinear", progress=False, lambda_tol=1e-6)
    from flexdyn.nonlinear.simulate import simulate

    link = flexdyn.load(EXAMPLES / "single_link.toml").description
    with pytest.raises(ModelError, match=r"option lambda_tol = 0.001 \(relative\) applies to 3D models only"):
        simulate(link, t_end=0.01, dt=1e-3, lambda_tol=1e-3)
    # the 3D default given explicitly is refused too: a set option is never silently ignored
    from flexdyn.nonlinear.options import LAMBDA_TOL_3D

    with pytest.raises(ModelError, match=r"option lambda_tol = .* applies to 3D models only"):
        simulate(link, t_end=0.01, dt=1e-3, lambda_tol=LAMBDA_TOL_3D)
    # reuse_steps reaches the 2D integrator: 1 refreshes the iteration matrix at every step
    every_step = simulate(link, t_end=0.01, dt=1e-3, reuse_steps=1)
    reused = simulate(link, t_end=0.01, dt=1e-3, reuse_steps=8)
    assert every_step.stats.factorizations >= every_step.stats.steps > reused.stats.factorizations


def test_options_object_and_keywords_combine():
    model = flexdyn.load(EXAMPLES / "fourbar.toml")
    base = flexdyn.KedOptions(flexible="links", n_segments=10)
    res = flexdyn.simulate(model, method="ked", progress=False, options=base, n_segments=20)
    same = flexdyn.simulate(model, method="ked", progress=False, flexible="links", n_segments=20)
    assert np.array_equal(res["deviation:P"], same["deviation:P"])
    with pytest.raises(ModelError, match="must be a KedOptions"):
        flexdyn.simulate(model, method="ked", progress=False, options=flexdyn.NonlinearOptions())


def test_methods_and_cases_a_model_does_not_have_are_refused():
    with pytest.raises(ModelError, match="a serial arm file runs with rigid or nonlinear"):
        flexdyn.simulate(flexdyn.load(EXAMPLES / "percussion_arm.toml"), method="ked", progress=False)
    with pytest.raises(ModelError, match="no load case 'lift'; known: lifting, holding"):
        flexdyn.simulate(flexdyn.load(EXAMPLES / "hydraulic_boom.toml"), case="lift", progress=False)
    with pytest.raises(ModelError, match="has 2 load cases"):
        flexdyn.simulate(flexdyn.load(EXAMPLES / "hydraulic_boom.toml"), progress=False)
    with pytest.raises(ModelError, match="has no motion"):
        flexdyn.simulate(flexdyn.load(EXAMPLES / "portal_frame.toml"), progress=False)
    with pytest.raises(ModelError, match="initial_state = 'quasi-static' does not apply to 2D models"):
        flexdyn.simulate(flexdyn.load(EXAMPLES / "single_link.toml"), "quick", "nonlinear", initial_state="quasi-static")
    with pytest.raises(ModelError, match="initial_state = 'quasi-static' does not apply to serial arms"):
        flexdyn.simulate(flexdyn.load(EXAMPLES / "percussion_arm.toml"), method="nonlinear", initial_state="quasi-static")


def test_mechanism_modes_along_the_motion_are_the_ked_modes():
    from flexdyn.ked.simulate import frequencies_along_motion

    model = flexdyn.load(EXAMPLES / "hydraulic_boom.toml")
    times, _, freqs = frequencies_along_motion(model.description, "lifting", n_samples=5, n_modes=4)
    for k in (0, 2, 4):
        shapes = flexdyn.modes(model, "lifting", t=float(times[k]), n_modes=4)
        # the same instantaneous structure and eigensolver at a grid instant; the pose is solved
        # along a shorter grid to t (Newton tolerance 1e-11 L per step, measured differences
        # <= 2e-10 relative) -> 1e-8
        assert np.allclose(shapes.frequencies_hz, freqs[k], rtol=1e-8, atol=0)
        assert shapes.shapes.shape[1] == 4 and shapes.points["T"].shape == (4, 2)
    # the boom lifts: the structure changes, so do its frequencies
    assert abs(freqs[4, 0] - freqs[0, 0]) > 1e-3 * freqs[0, 0]
    with pytest.raises(ModelError, match="lies outside case 'lifting'"):
        flexdyn.modes(model, "lifting", t=99.0)


def test_structure_modes_are_mass_normalised_and_match_the_modal_analysis():
    from flexdyn.fem.assembly import assemble_structure
    from flexdyn.fem.modal import modal_analysis

    model = flexdyn.load(EXAMPLES / "portal_frame.toml")
    shapes = flexdyn.modes(model, n_modes=4)
    system = assemble_structure(model.description)
    ref = modal_analysis(system.K, system.M, 4, constraints=system.constraints)
    assert np.allclose(shapes.frequencies_hz, ref.frequencies_hz, rtol=1e-12)
    gram = shapes.shapes.T @ (system.M @ shapes.shapes)
    assert np.allclose(gram, np.eye(4), atol=1e-8)
    df = shapes.to_dataframe()
    assert list(df["frequency"]) == list(shapes.frequencies_hz) and df.attrs["units"]["omega"] == "rad/s"
    with pytest.raises(ModelError, match="does not move"):
        flexdyn.modes(model, t=1.0)


def test_cli_options_go_through_the_options_dataclasses(tmp_path, capsys):
    from flexdyn.cli.main import main

    out = tmp_path / "x"
    assert main(["run", str(EXAMPLES / "fourbar.toml"), "--method", "nonlinear", "--rho-inf", "1.5", "--out", str(out)]) == 2
    assert "option rho_inf = 1.5 (spectral radius) must lie in [0, 1]" in capsys.readouterr().err
    assert main(["run", str(EXAMPLES / "fourbar.toml"), "--method", "ked", "--solver", "modal", "--substeps", "5",
                 "--out", str(out)]) == 2
    assert "substeps = 5 applies to the newmark solver" in capsys.readouterr().err
    assert not out.exists()
