"""A given initial elastic state from a file (planar nonlinear method): continuation, release from
a static deflection against closed form, and the file's checks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexdyn.errors import ModelError
from flexdyn.model.flexible import Anchor, Beam, BeamProperties, FlexibleSystem, Joint, PointLoad
from flexdyn.model.state_file import STATE_COLUMNS_2D, write_state_csv
from flexdyn.nonlinear.given_state import part_states, write_final_state
from flexdyn.nonlinear.simulate import simulate_trajectory, solve_static

BETA1 = 1.8751040687  # first root of cos(b) cosh(b) = -1 (clamped-free Euler-Bernoulli beam)
W1 = BETA1**2  # rad/s for EI = rhoA = L = 1
T1 = 2 * math.pi / W1


def _cantilever(load: float, n: int = 8) -> FlexibleSystem:
    # EI = rhoA = L = 1; stiff in shear and tension, tiny rotary inertia: Euler-Bernoulli limit
    props = BeamProperties(EA=1e6, GAy=1e6, EIz=1.0, rhoA=1.0, rhoIz=1e-6)
    loads = (PointLoad(name="P", at=Anchor(body="b", end="end"), force=(0.0, -load)),) if load else ()
    return FlexibleSystem(name="c", dim=2, loads=loads,
                          beams=(Beam(name="b", start=(0, 0), end=(1, 0), n_elements=n, properties=props),),
                          joints=(Joint(name="root", kind="clamp", b=Anchor(body="b", end="start")),))


@pytest.mark.parametrize("rho_inf", [1.0, 0.9])
def test_a_run_started_from_another_runs_end_continues_it(tmp_path, rho_inf):
    # a tip load applied suddenly: the tip swings (moving at the split). Run 0..2T at once, and
    # 0..T then T..2T from the state file the first half wrote (loads are constant, so the
    # restart's clock offset does not matter)
    model, dt = _cantilever(0.05), T1 / 100
    _, full = simulate_trajectory(model, t_end=2 * T1, dt=dt, rho_inf=rho_inf)
    s1, first = simulate_trajectory(model, t_end=T1, dt=dt, rho_inf=rho_inf)
    write_final_state(tmp_path / "end.csv", s1, first)
    _, second = simulate_trajectory(model, t_end=T1, dt=dt, rho_inf=rho_inf, state_file=str(tmp_path / "end.csv"))
    k = len(first.time) - 1
    y_full, y_cont = np.asarray(full.q)[k:, -2], np.asarray(second.q)[:, -2]
    diff = float(np.abs(y_full - y_cont).max())
    if rho_inf == 1.0:
        # without numerical damping the algorithmic acceleration equals the consistent one the
        # restart computes: the runs agree to Newton's tolerance (1e-8 of L = 1 m); seen 6.5e-16 m
        assert diff < 1e-8
    else:
        # with rho_inf < 1 the restart resets the algorithmic acceleration to the consistent one,
        # a perturbation of the integrator's own local error: it must stay far below the global
        # step error, measured as the difference to the run at dt/2 (seen 1.6e-7 against 3.5e-4 m)
        _, half = simulate_trajectory(model, t_end=2 * T1, dt=dt / 2, rho_inf=rho_inf)
        step_error = float(np.abs(y_full - np.asarray(half.q)[::2][k:, -2]).max())
        assert diff < 0.01 * step_error


def test_cantilever_released_from_its_static_deflection_oscillates_in_mode_one(tmp_path):
    # static tip load P, then released (no load): w_tip(t) = sum_i c_i cos(w_i t) with the
    # first mode's c_1 = P phi_1(L)^2 / (w_1^2 rhoA L) = 4 P L^3 / (beta_1^4 EI) (phi_1(L) = 2 for
    # the mode normalised to int phi^2 = L); 0.9707 of the static P L^3/(3 EI)
    P = 1e-3  # P L^2/EI = 1e-3: linear range (geometric nonlinearity ~1e-6)
    sys0, q = solve_static(_cantilever(P, 16), n_increments=1)
    write_state_csv(tmp_path / "static.csv", part_states(sys0, q, np.zeros_like(q)))
    _, traj = simulate_trajectory(_cantilever(0.0, 16), t_end=4 * T1, dt=T1 / 200, rho_inf=1.0,
                                  state_file=str(tmp_path / "static.csv"))
    y, t = np.asarray(traj.q)[:, -2], traj.time
    assert y[0] == q[-2]  # the file holds float64 exactly (%.17g)
    up = [t[i] - y[i] * (t[i + 1] - t[i]) / (y[i + 1] - y[i]) for i in range(len(y) - 1) if y[i] < 0 <= y[i + 1]]
    period = (up[-1] - up[0]) / (len(up) - 1)
    # the second mode (c_2/c_1 ~ 0.027) moves each zero crossing by up to (c_2/c_1) T/(2 pi)
    # = 4e-3 T, i.e. 1.4e-3 T over 3 periods; integrator (w h)^2/12 = 8e-5; 16 elements ~1e-4;
    # seen -2.4e-4 -> 3e-3
    assert abs(period / T1 - 1) < 3e-3
    n_per = int(t[-1] / period)
    m = t <= n_per * period
    c1 = 2 / (n_per * period) * np.trapezoid(y[m] * np.cos(2 * math.pi / period * t[m]), t[m])
    # projection on cos(w_1 t) over 3 whole periods: higher modes leak ~(c_2/c_1)/(pi N) ~ 3e-3,
    # sampling h = T/200 ~1e-4; seen -2.1e-3 -> 5e-3
    assert abs(c1 / (-4 * P / BETA1**4) - 1) < 5e-3


def _write(path, rows, header=",".join(STATE_COLUMNS_2D)):
    path.write_text(header + "\n" + "\n".join(rows) + "\n")
    return str(path)


def _rows(n=8, skip=(), change=None):
    rows = []
    for i in range(n + 1):
        if i in skip:
            continue
        vals = ["b", str(i), "0", "0", "0", "0", "0", "0"]
        if change and i in change:
            col, val = change[i]
            vals[STATE_COLUMNS_2D.index(col)] = val
        rows.append(",".join(vals))
    return rows


@pytest.mark.parametrize("rows, header, message", [
    (_rows(), "part,node,ux,uy,rz", "line 1: header 'part,node,ux,uy,rz' must be exactly"),
    (_rows() + ["arm,0,0,0,0,0,0,0"], None, "column part: 'arm' is no beam or rigid body"),
    (_rows() + ["b,9,0,0,0,0,0,0"], None, "column node: 9 is outside 0 .. 8"),
    (_rows() + ["b,x,0,0,0,0,0,0"], None, "column node: 'x' is not an integer"),
    (_rows() + ["b,3,0,0,0,0,0,0"], None, "part 'b' node 3 repeats line 5"),
    (_rows(change={4: ("vy", "nan")}), None, "line 6, column vy: 'nan' must be a finite number (m/s)"),
    (_rows(change={4: ("uy", "abc")}), None, "line 6, column uy: 'abc' must be a finite number (m)"),
    (_rows(skip=(2,)), None, "missing: 'b' node 2"),
    (_rows(change={0: ("uy", "0.01")}), None, "part 'b' node 0: uy = 0.01, vy = 0 on a supported DOF"),
])
def test_bad_state_files_are_named_with_line_column_value_and_rule(tmp_path, rows, header, message):
    path = _write(tmp_path / "s.csv", rows, header or ",".join(STATE_COLUMNS_2D))
    with pytest.raises(ModelError, match="s.csv") as err:
        simulate_trajectory(_cantilever(0.0), t_end=0.01, dt=0.01, state_file=path)
    assert message in str(err.value)


def test_state_file_is_refused_where_it_does_not_apply(tmp_path):
    with pytest.raises(ModelError, match="not found"):
        simulate_trajectory(_cantilever(0.0), t_end=0.01, dt=0.01, state_file=str(tmp_path / "none.csv"))
    with pytest.raises(ModelError, match="give initial_state .'static'. or state_file"):
        simulate_trajectory(_cantilever(0.0), t_end=0.01, dt=0.01, state_file="x.csv", initial_state="static")
    from flexdyn.nonlinear.options import NonlinearOptions

    with pytest.raises(ModelError, match="state_file = 'x.csv' does not apply to 3D models"):
        NonlinearOptions(state_file="x.csv").start(("undeformed", "static"), "undeformed", "3D models")


def test_given_velocities_must_move_with_the_joints(tmp_path):
    # a cart on a free horizontal slider: along the guide any speed is a valid start (and the cart
    # keeps it: no force acts along x); across it, 1 % of the speed breaks the slider's rows
    from flexdyn.model.nonlinear_loader import flexible_system_from_dict

    model, _ = flexible_system_from_dict({
        "system": {"name": "cart", "dim": 2, "gravity": [0, -9.81]},
        "bodies": {"cart": {"mass": "50 kg", "inertia": "2 kg m^2", "position": [0, 0]}},
        "sliders": {"guide": {"b": "cart", "point": [0, 0], "direction": [1, 0]}},
        "simulation": {"t_end": "0.1 s", "dt": "1 ms"},
    })
    along = _write(tmp_path / "along.csv", ["cart,0,0,0,0,1,0,0"])
    _, traj = simulate_trajectory(model, t_end=0.1, dt=1e-3, state_file=along)
    assert np.asarray(traj.q)[-1, 0] == pytest.approx(0.1, rel=1e-9)
    across = _write(tmp_path / "across.csv", ["cart,0,0,0,0,1,0.01,0"])
    with pytest.raises(ModelError, match=r"across.csv.*velocities break slider 'guide'.*rate is 0.01 .*above 0.001"):
        simulate_trajectory(model, t_end=0.1, dt=1e-3, state_file=across)
