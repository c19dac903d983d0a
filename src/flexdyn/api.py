"""flexdyn's front door: `load` a model file, `simulate` it with a method, read the `SimulationResult`.

    import flexdyn
    model = flexdyn.load("examples/fourbar.toml")        # any model kind; model.cases, model.kind
    res = flexdyn.simulate(model, case="run", method="ked", progress=False, n_segments=20)
    df = res.to_dataframe()                                # time histories, units in df.attrs
    shapes = flexdyn.modes(model, case="run", t=0.5)       # modes anywhere along the motion

Methods per model kind (`flexdyn.model.loader.METHODS`): planar mechanisms ``rigid``, ``ked``,
``nonlinear``; serial arms ``rigid``, ``nonlinear``; ``[system]`` files ``nonlinear``. Keyword
options are checked against the method's options dataclass (`RigidOptions`, `KedOptions`,
`NonlinearOptions`, which hold the defaults); an options object may be passed as ``options=``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from flexdyn.errors import ModelError
from flexdyn.ked.options import KedOptions
from flexdyn.model.loader import Model, load_model, model_from_dict
from flexdyn.nonlinear.options import NonlinearOptions
from flexdyn.options import options_from
from flexdyn.results import ModeShapes, SimulationResult
from flexdyn.rigid.options import RigidOptions

__all__ = ["load", "load_dict", "simulate", "modes", "options_for", "Model", "RigidOptions", "KedOptions",
           "NonlinearOptions"]

OPTIONS: dict[str, type] = {"rigid": RigidOptions, "ked": KedOptions, "nonlinear": NonlinearOptions}

Options = RigidOptions | KedOptions | NonlinearOptions


def load(path: str | Path) -> Model:
    """Read any model file (planar mechanism, serial arm, ``[system]`` file, frame structure)."""
    return load_model(path)


def load_dict(data: Mapping[str, Any], *, source: str | None = None) -> Model:
    """A `Model` from an already parsed TOML document (``source`` names it in messages)."""
    return model_from_dict(data, source=source)


def options_for(method: str, options: Options | None = None, **given: Any) -> Options:
    """The options object of ``method`` from keywords (over ``options``), checked.

    Raises
    ------
    ModelError
        For an unknown method, an unknown option ("did you mean") or a bad value.
    """
    cls = OPTIONS.get(method)
    if cls is None:
        raise ModelError(f"method = {method!r}: known methods are {', '.join(map(repr, OPTIONS))}")
    if options is not None and not isinstance(options, cls):
        raise ModelError(f"method {method}: options = {type(options).__name__}(...) must be a {cls.__name__}")
    return options_from(cls, given, method=method, base=options)  # type: ignore[return-value]


def simulate(
    model: Model | str | Path,
    case: str | None = None,
    method: str = "rigid",
    progress: bool = True,
    *,
    options: Options | None = None,
    **given: Any,
) -> SimulationResult:
    """Simulate one load case of ``model`` with ``method`` (``"rigid"``, ``"ked"``, ``"nonlinear"``).

    Parameters
    ----------
    model
        A `Model` (`load`), or a model file's path.
    case
        Load case name (`Model.cases`); None: the only one (or a ``[system]`` file's ``default``).
    method
        Which method; `Model.methods` lists those this model kind supports.
    progress
        Show a progress bar on stderr (hidden when stderr is not a terminal).
    options, **given
        The method's options object and/or its fields as keywords (keywords win).

    Returns
    -------
    SimulationResult
        The same type for every method and model kind; ``meta["case"]`` names the case.

    Raises
    ------
    ModelError
        For a method the model kind does not support, an unknown case or a bad option.
    """
    m = model if isinstance(model, Model) else load_model(model)
    opts = options_for(method, options, **given)
    if method not in m.methods:
        supported = " or ".join(m.methods) if m.methods else "no method (it has no motion; use flexdyn.modes)"
        raise ModelError(f"method {method!r}: a {m.kind.replace('_', ' ')} file runs with {supported}",
                         source=m.source)
    name = m.case_name(case)
    if m.kind == "mechanism":
        result = _simulate_mechanism(m, name, method, opts, progress)
    elif m.kind == "serial_arm":
        result = _simulate_serial_arm(m, method, opts, progress)
    else:
        assert isinstance(opts, NonlinearOptions)
        result = _simulate_flexible_system(m, name, opts, progress)
    result.meta.setdefault("case", name)
    result.meta.setdefault("model_kind", m.kind)
    if m.source is not None:
        result.meta.setdefault("model_file", m.source)
    return result


def _simulate_mechanism(m: Model, case: str, method: str, opts: Options, progress: bool) -> SimulationResult:
    mechanism = m.description
    if method == "rigid":
        from flexdyn.rigid.simulate import simulate_rigid

        assert isinstance(opts, RigidOptions)
        return simulate_rigid(mechanism, case, options=opts.kinematics, progress=progress)
    if method == "ked":
        from flexdyn.ked.method import run as run_ked

        assert isinstance(opts, KedOptions)
        return run_ked(mechanism, mechanism.case(case), opts, progress=progress)
    from flexdyn.nonlinear.method import run as run_nonlinear

    assert isinstance(opts, NonlinearOptions)
    return run_nonlinear(mechanism, mechanism.case(case), opts, progress=progress)


def _simulate_serial_arm(m: Model, method: str, opts: Options, progress: bool) -> SimulationResult:
    arm = m.description
    if method == "rigid":
        from flexdyn.rigid.serial_dynamics import simulate_serial_rigid

        assert isinstance(opts, RigidOptions)
        return simulate_serial_rigid(arm, n_samples=opts.n_samples)
    from flexdyn.nonlinear.serial_arm import flexible_analysis

    assert isinstance(opts, NonlinearOptions) and m.flexible is not None
    settings = dataclasses.replace(m.flexible, time_step=opts.dt if opts.dt is not None else m.flexible.time_step,
                                   rho_inf=opts.rho(m.flexible.rho_inf))
    default = "given" if settings.state_file is not None else settings.start
    start = opts.start(("undeformed", "static", "given"), default, "serial arms")
    return flexible_analysis(arm, settings, start=start, options=opts, progress=progress)


def _simulate_flexible_system(m: Model, case: str, opts: NonlinearOptions, progress: bool) -> SimulationResult:
    from flexdyn.nonlinear.simulate import simulate as simulate_system

    chosen = m.settings[case]
    resolved = dataclasses.replace(opts, rho_inf=opts.rho(chosen.rho_inf),
                                   output_every=opts.output_every if opts.output_every is not None else chosen.output_every)
    if chosen.state_file is not None and opts.state_file is None and opts.initial_state is None:
        resolved = dataclasses.replace(resolved, state_file=chosen.state_file)  # the file's [system] state_file
    return simulate_system(m.description, t_end=chosen.t_end, dt=opts.dt if opts.dt is not None else chosen.dt,
                           options=resolved, progress=progress)


def modes(
    model: Model | str | Path,
    case: str | None = None,
    t: float | None = None,
    *,
    n_modes: int = 6,
    flexible: str | tuple[str, ...] = "all",
    lumped: bool = False,
    eigensolver: str = "auto",
) -> ModeShapes:
    """Natural frequencies and mass-normalised mode shapes.

    Planar mechanism: of its instantaneous structure (KED) at time ``t`` (s; default the case's
    start) of ``case``, ``flexible`` parts as in KED. Frame structure: of the structure
    (``lumped`` mass, ``eigensolver`` ``"auto"``/``"dense"``/``"sparse"``; no case or time).
    Serial arm: of the flexible chain frozen at time ``t`` (default 0) of its joint laws, joints
    locked (`flexdyn.nonlinear.serial_arm.arm_modes`).

    Raises
    ------
    ModelError
        For another model kind, or a bad case, time or ``n_modes``.
    """
    m = model if isinstance(model, Model) else load_model(model)
    if n_modes < 1:
        raise ModelError(f"modes: n_modes = {n_modes} must be at least 1")
    if m.kind == "mechanism":
        from flexdyn.ked.modes import instantaneous_modes

        return instantaneous_modes(m.description, m.case_name(case), t, flexible=flexible, n_modes=n_modes)
    if m.kind == "structure":
        if t is not None:
            raise ModelError(f"modes: t = {t!r} s: a frame structure does not move; leave t out", source=m.source)
        from flexdyn.fem.modes import structure_modes

        m.case_name(case)
        return structure_modes(m.description, n_modes=n_modes, lumped=lumped, eigensolver=eigensolver)
    if m.kind == "serial_arm" and m.flexible is not None:
        from flexdyn.nonlinear.serial_arm import arm_modes

        m.case_name(case)
        return arm_modes(m.description, m.flexible, t, n_modes=n_modes)
    raise ModelError(f"modes: a {m.kind.replace('_', ' ')} file has no mode analysis here yet; "
                     "planar mechanisms, serial arms with flexible links and frame structures have", source=m.source)
