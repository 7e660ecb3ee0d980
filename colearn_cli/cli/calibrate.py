"""`colearn calibrate`: guided steps that record the workspace box and the palm axis from live tracking."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from colearn_cli.cli.common import fail, handle_errors

HardwareOption = Annotated[
    str,
    typer.Option(
        "--hardware",
        help="Hardware profile: a shipped name (iiwa_stack, lbr_fri_ros2, iiwa_stack_natnet) or a TOML path.",
    ),
]


def register(app: typer.Typer) -> None:
    app.command("calibrate")(calibrate_command)


def _ask(text: str) -> None:
    typer.prompt(text, default="", show_default=False, prompt_suffix=" ")


@handle_errors
def calibrate_command(
    hardware: HardwareOption = "iiwa_stack",
    out: Annotated[
        Path | None,
        typer.Option(
            "--out",
            help="Where to write the calibrated profile (default: the --hardware file itself; required for a shipped name).",
        ),
    ] = None,
    points: Annotated[
        int,
        typer.Option(
            "--points",
            min=0,
            max=20,
            help="Also fit the tracker-to-robot transform from this many glove-on-tool points (0: keep the profile's; 3 or more to fit).",
        ),
    ] = 0,
    sweep_seconds: Annotated[
        float,
        typer.Option(
            "--sweep-seconds",
            min=0.0,
            help="Record the workspace sweep for this long (0: until you press Enter).",
        ),
    ] = 0.0,
    hold_seconds: Annotated[
        float,
        typer.Option("--hold-seconds", min=0.05, help="How long each still pose is averaged."),
    ] = 1.0,
    margin: Annotated[
        float,
        typer.Option(
            "--margin", min=0.0, max=0.5, help="Grow the swept box by this much on every side, m."
        ),
    ] = 0.0,
) -> None:
    """Record the workspace box and the palm axis from live glove tracking, into a hardware profile.

    The steps: (optional) touch the robot's tool centre with the glove at a few arm positions to
    fit the tracker-to-robot transform; sweep the glove through the space where a hand counts
    as "in the workspace"; hold the palm up (records the palm axis), then down (checks it).
    Nothing moves the robot: jog it with its own pendant for the transform points.

    Example:

        colearn calibrate --hardware iiwa_stack --out protocols/hardware/mylab.toml --margin 0.02
    """
    import numpy as np

    from colearn_cli.worlds.base import WorldError
    from colearn_cli.worlds.calibration import (
        CalibrationError,
        GloveFeed,
        fit_transform,
        palm_angle_deg,
        palm_axis,
        to_base,
        workspace_box,
    )
    from colearn_cli.worlds.hardware import (
        HARDWARE_DIR,
        HardwareError,
        load_hardware,
        resolve_hardware_path,
        updated_toml,
    )

    try:
        profile = load_hardware(hardware)
    except HardwareError as exc:
        raise fail(str(exc)) from None
    source = resolve_hardware_path(hardware)
    if out is None:
        if source.resolve().parent == HARDWARE_DIR.resolve():
            raise fail(
                f"--hardware {hardware} is a shipped profile; give --out PATH for the calibrated copy"
            )
        out = source
    if 0 < points < 3:
        raise fail(
            f"--points {points}: the transform needs at least 3 points (or 0 to keep the profile's)"
        )
    where = (
        profile["glove.pose_topic"]
        if profile["glove.source"] == "ros"
        else f"NatNet rigid body {profile['glove.rigid_body_id']}"
    )
    typer.echo(f"Calibrating {profile.name}: glove from {where}.")
    try:
        feed = GloveFeed(profile, need_robot=points > 0)
    except WorldError as exc:
        raise fail(str(exc), code=1) from None
    try:
        if not feed.wait_valid(float(profile["bridge.connect_timeout_s"])):
            raise fail(
                f"no valid glove tracking from {where}: is the rigid body visible and streamed?",
                code=1,
            )
        rotation = np.array(profile["calibration.rotation"], float)
        translation = np.array(profile["calibration.translation_m"], float)
        updates: dict = {}

        def still(label: str) -> list:
            samples = [s for s in feed.record(hold_seconds) if s.valid]
            if not samples:
                raise CalibrationError(f"{label}: the glove was not tracked; keep it in view")
            return samples

        # 1. the transform (optional)
        if points:
            tracker_pts, robot_pts = [], []
            for k in range(1, points + 1):
                _ask(
                    f"[transform {k}/{points}] Jog the arm somewhere new, touch its tool centre with the glove, hold still, press Enter"
                )
                samples = still(f"point {k}")
                with feed.lock:
                    robot = feed.robot_position
                if robot is None:
                    raise CalibrationError(
                        f"no arm state on {profile['arm.state_topic']}; the transform needs the tool position"
                    )
                tracker_pts.append(np.mean([s.position for s in samples], axis=0))
                robot_pts.append(np.array(robot, float))
            rotation, translation, rms = fit_transform(tracker_pts, robot_pts)
            typer.echo(f"  transform fitted: RMS error {rms * 1000:.1f} mm over {points} points")
            if rms > 0.02:
                typer.echo(
                    "  warning: more than 2 cm of error; check that the glove touched the tool centre each time"
                )
            updates["calibration.rotation"] = [
                [round(float(x), 6) for x in row] for row in rotation
            ]
            updates["calibration.translation_m"] = [round(float(x), 5) for x in translation]

        # 2. the workspace box
        if sweep_seconds > 0:
            _ask(
                f"[workspace] Press Enter, then for {sweep_seconds:g} s move the glove through every corner of the workspace"
            )
            sweep = feed.record(sweep_seconds)
        else:
            _ask(
                "[workspace] Press Enter, then move the glove through every corner of the workspace"
            )
            feed.start_recording()
            _ask("  ... press Enter when done")
            sweep = feed.stop_recording()
        base_pts = [
            to_base(profile, s.position, rotation, translation)
            for s in sweep
            if s.valid and s.position is not None
        ]
        lo, hi = workspace_box(base_pts, margin)
        typer.echo(f"  workspace box: lo {lo}  hi {hi}  ({len(base_pts)} tracked positions)")
        updates["calibration.workspace_lo"], updates["calibration.workspace_hi"] = lo, hi

        # 3. the palm axis, then a check with the palm down
        _ask("[palm] Hold the hand flat inside the workspace, palm UP, press Enter and keep still")
        up = still("palm up")
        axis = palm_axis([s.orientation for s in up], rotation)
        typer.echo(f"  palm axis in the glove's frame: {axis}")
        _ask("[palm] Now palm DOWN, press Enter and keep still")
        down = still("palm down")
        err = float(
            np.mean([palm_angle_deg(s.orientation, axis, rotation, up=False) for s in down])
        )
        typer.echo(f"  palm down reads {err:.0f} degrees from straight down")
        if err > 45:
            typer.echo(
                "  warning: palm down does not read as down; repeat the palm step with the hand flat"
            )
        updates["calibration.palm_axis"] = axis
    except CalibrationError as exc:
        raise fail(str(exc)) from None
    finally:
        feed.close()
    try:
        calibrated = profile.with_values(updates, origin=str(out))
    except HardwareError as exc:
        raise fail(str(exc)) from None
    out.parent.mkdir(parents=True, exist_ok=True)
    # the source file with the calibrated values put in: its comments and layout stay
    text = updated_toml(source.read_text(encoding="utf-8"), {k: calibrated[k] for k in updates})
    out.write_text(text, encoding="utf-8")
    typer.echo(f"Wrote {out}. Check it with: colearn doctor --world ros --hardware {out}")
