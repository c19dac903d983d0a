"""Serial arms on the nonlinear 3D engine: a D-H arm as a chain of flexible links.

`build_flexible_model` turns a `SerialArm` (every link flexible, with a section and a material)
into a `flexdyn.nonlinear.spatial.chain` model: link i is a geometrically exact beam from the
origin of D-H frame i-1 to that of frame i in the start pose, joint i turns about (prismatic:
slides along) z_{i-1} and follows its law (held after the move). `flexible_analysis` simulates it; `start_frequencies`
gives the natural frequencies of the start pose. The ``[flexible]`` table of a serial-arm file
sets the discretisation (`parse_flexible_settings`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexdyn.errors import ModelError, ProblemCollector
from flexdyn.kinematics.serial import forward_kinematics
from flexdyn.model.material import Material
from flexdyn.model.signals import ConstantSignal
from flexdyn.model.serial_arm import SerialArm, beam_frame
from flexdyn.model.serial_loader import FlexibleSettings, parse_flexible_settings
from flexdyn.nonlinear.options import NonlinearOptions
from flexdyn.results import ModeShapes, SimulationResult

FloatArray = NDArray[np.float64]

__all__ = ["FlexibleSettings", "parse_flexible_settings", "build_flexible_model", "flexible_analysis", "start_frequencies", "arm_modes"]


def build_flexible_model(arm: SerialArm, settings: FlexibleSettings, *, stiffness_scale: float = 1.0,
                         pose: FloatArray | None = None) -> Any:
    """The arm as a chain of geometrically exact 3D beams (`flexdyn.nonlinear.spatial.chain`).

    Link i is a beam from the origin of D-H frame i-1 to that of frame i in the start pose
    (q = 0), with its section's y axis along the one the rigid model uses; its lumped mass sits
    at the beam end that ``lumped_position`` names (0 or 1). Joint i turns about ``z_{i-1}``
    and follows its law (held after the move); a prismatic joint i is a driven slider along
    ``z_{i-1}`` on a guide carried by link i-1's end (`SliderConstraint`), the link keeping its
    home-pose shape. ``stiffness_scale`` multiplies Young's modulus
    (the rigid-limit check); the density is unchanged. ``pose`` (joint angles, rad): build the
    chain in that pose with every joint locked there (the frozen arm of `arm_modes`).

    Raises
    ------
    ModelError
        If a link is not flexible, has a lumped mass inside the link, or the tool point is not
        the origin of the last frame.
    """
    from flexdyn.nonlinear.spatial.chain import ChainJoint, ChainLink, build_chain

    c = ProblemCollector()
    if np.linalg.norm(arm.tool) > 0:
        c.add(f"serial arm '{arm.name}': the flexible model's tip is the end of the last link; tool = {arm.tool.tolist()} m must be 0")
    if len(settings.elements_per_link) != arm.n_joints:
        c.add(f"flexible.elements_per_link: {len(settings.elements_per_link)} entries for {arm.n_joints} links")
    frames = forward_kinematics(arm.dh, np.zeros(arm.n_joints) if pose is None else np.asarray(pose, dtype=float))
    links = []
    joints = []
    prismatic = arm.dh.is_prismatic
    for i, link in enumerate(arm.links):
        if not link.flexible or link.section is None or link.material is None:
            c.add(f"link '{link.name}': the flexible analysis needs every link flexible with a section and a material")
            continue
        if link.lumped_mass > 0 and link.lumped_position not in (0.0, 1.0):
            c.add(f"link '{link.name}': lumped_position = {link.lumped_position} must be 0 or 1 for the flexible chain (a beam end)")
            continue
        R = frames[i + 1, :3, :3]
        start, end = frames[i, :3, 3], frames[i + 1, :3, 3]
        if prismatic[i]:  # the link keeps its home-pose shape, carried by frame i as it slides
            start = R @ link.dh.beam_start() + end
        _, _, axes = beam_frame(link.dh)
        y_axis = R @ axes[:, 1]
        mat = link.material
        if stiffness_scale != 1.0:
            mat = Material(name=f"{mat.name} x{stiffness_scale:g}", E=mat.E * stiffness_scale, nu=mat.nu, rho=mat.rho, yield_stress=mat.yield_stress)
        at_end = link.lumped_position == 1.0
        links.append(ChainLink(
            name=link.name, start=tuple(start), end=tuple(end), section=link.section, material=mat,
            n_elements=settings.elements_per_link[i] if i < len(settings.elements_per_link) else 4,
            y_axis=tuple(y_axis),
            start_mass=0.0 if at_end else link.lumped_mass, end_mass=link.lumped_mass if at_end else 0.0,
        ))
        law = arm.joint_laws[i]
        drive = law if pose is None else ConstantSignal(name=f"{law.name} locked", value=0.0)
        if prismatic[i]:
            joints.append(ChainJoint(name=law.name, axis=tuple(frames[i, :3, 2]), kind="prismatic", position=drive))
        else:
            joints.append(ChainJoint(name=law.name, axis=tuple(frames[i, :3, 2]), angle=drive))
    c.raise_if_any()
    return build_chain(name=arm.name, links=links, joints=joints, gravity=tuple(arm.gravity))


def flexible_analysis(
    arm: SerialArm, settings: FlexibleSettings, *, t_end: float | None = None, stiffness_scale: float = 1.0,
    start: str | None = None, options: NonlinearOptions | None = None, progress: bool = False,
) -> SimulationResult:
    """Simulate the flexible arm with the nonlinear 3D engine (no damping) to ``t_end`` (default
    ``arm.end_time``). Returns the engine's `SimulationResult` (``point:tip``, ``point:<link>.end``,
    ``joint_angle:<j>``, ``joint_torque:<j>``, prismatic joints' ``joint_position:<j>`` (m),
    ``joint_velocity:<j>`` (m/s), ``joint_force:<j>`` (N), ``stress_vm_max:<link>``, energies). ``start``
    (``"undeformed"``, ``"static"`` or ``"given"``: from ``options.state_file``, else
    ``settings.state_file``; default: ``"given"`` when either names a file, else
    ``settings.start``) overrides ``settings.start`` (and ``settings.state_file``);
    ``options`` sets the integrator (its ``rho_inf`` and start are those of ``settings``)."""
    from flexdyn.nonlinear.spatial.simulate3d import simulate

    model = build_flexible_model(arm, settings, stiffness_scale=stiffness_scale)
    given_file = options.state_file if options is not None and options.state_file is not None else settings.state_file
    chosen = start if start is not None else ("given" if given_file is not None else settings.start)
    opts = NonlinearOptions.of(options, {"rho_inf": settings.rho_inf,
                                         "initial_state": None if chosen == "given" else chosen,
                                         "state_file": given_file if chosen == "given" else None})
    res = simulate(model, t_end=arm.end_time if t_end is None else t_end, dt=settings.time_step, options=opts,
                   progress=progress)
    for law, slides in zip(arm.joint_laws, arm.dh.is_prismatic):
        if slides:  # the names the rigid serial-arm run gives a prismatic joint
            for engine_key, arm_key in (("slider_position", "joint_position"), ("slider_velocity", "joint_velocity"),
                                        ("slider_force", "joint_force")):
                res.signals[f"{arm_key}:{law.name}"] = res.signals[f"{engine_key}:{law.name}"]
                res.units[f"{arm_key}:{law.name}"] = res.units[f"{engine_key}:{law.name}"]
    return res


def start_frequencies(arm: SerialArm, settings: FlexibleSettings, n_modes: int = 6) -> FloatArray:
    """Lowest natural frequencies (Hz) of the flexible arm in its start pose, joints locked."""
    from flexdyn.nonlinear.spatial.simulate3d import natural_frequencies

    return natural_frequencies(build_flexible_model(arm, settings), n_modes=n_modes)


def arm_modes(arm: SerialArm, settings: FlexibleSettings, t: float | None = None, *, n_modes: int = 6) -> ModeShapes:
    """Modes of the flexible arm frozen at time ``t`` (s, default 0) of its rigid motion: the
    chain built in the pose ``q(t)`` of the joint laws, joints locked, links undeformed (no
    gravity or inertia preload in the stiffness). Shapes on the 3D engine's node DOFs (6 a node),
    ``shapes.T M shapes = I``; ``points['tip']`` the tip's translation in each mode; ``meta``
    holds the nodes' positions (``nodes``, m) and the elements' node pairs (``elements``).

    Raises
    ------
    ModelError
        If ``t`` lies outside [0, end_time] or ``n_modes`` < 1.
    """
    from flexdyn.nonlinear.spatial.simulate3d import System3D, natural_modes

    t0 = 0.0 if t is None else float(t)
    if not (0.0 <= t0 <= arm.end_time + 1e-12):
        raise ModelError(f"modes: t = {t0!r} s lies outside serial arm '{arm.name}''s motion [0, {arm.end_time:g}] s")
    if n_modes < 1:
        raise ModelError(f"modes: n_modes = {n_modes} must be at least 1")
    q = arm.joint_motion(t0)[0]
    system = System3D(build_flexible_model(arm, settings, pose=q))
    freqs, phi = natural_modes(system, n_modes=n_modes)
    nodes = np.asarray(system.x0, dtype=float)
    tip_end = forward_kinematics(arm.dh, q)[-1, :3, 3]
    tip = int(np.argmin(np.linalg.norm(nodes - tip_end, axis=1)))
    points = {"tip": np.asarray(phi[6 * tip:6 * tip + 3, :].T)}
    meta = {"model": arm.name, "case": "motion", "t": t0, "joint_angles_rad": q.tolist(),
            "nodes": nodes, "elements": np.asarray(system.conn), "eigensolver": "dense (3D engine, joints locked)"}
    return ModeShapes(frequencies_hz=freqs, shapes=phi, points=points, meta=meta)
