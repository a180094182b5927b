"""Messages of the physical manikin (the sim's ``physics:`` mode), written by the sim each tick.

``world/physics`` (:class:`PhysicsState`): the control points (target, pose, error),
the guides (on/off, their error, their stored energy), the tools' poses, the contacts,
the skin's distances, the joint-limit count and the energy ledger of the passivity check.
``world/feasibility`` (:class:`Feasibility`): the control points that cannot follow
their targets ("the manikin cannot do what the actor does", paper section 4.2).

Conventions of ``messages.py``: metres, radians, quaternions (x, y, z, w), integer ticks.
"""

from __future__ import annotations

import msgspec

from ardoise.bus.messages import Message, Pose, _finite


class PointState(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """One control point at the end of the tick."""

    name: str
    frame: str
    target: Pose
    pose: Pose
    position_error_m: float  # |p_d − p| [m]
    orientation_error_rad: float  # |log3(R_d Rᵀ)| [rad]; 0 when the target has no orientation


class GuideState(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """One virtual guide at the end of the tick; the error is measured whether the guide is on or off."""

    name: str
    kind: str  # prismatic | orientation
    enabled: bool
    axis_error_rad: float  # prismatic: angle between the tool axis and the guide axis; orientation: lamp axis vs the spot
    offset_m: float  # prismatic: distance of the frame from the guide line [m]; orientation: 0
    stored_j: float  # energy in its spring [J] (0 when off)


class Energy(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """The passivity ledger since tick 0 [J] (``sim/physics/guides.py``: EnergyLedger)."""

    supplied_j: float  # by the targets' motion, the constraints and the guide switches
    stored_j: float  # in the springs (and the kinetic energy, second order)
    dissipated_j: float  # by B_a and the dampers
    worst_excess_j: float  # max over the run of stored − stored₀ − supplied (≤ 0: passive)
    passive: bool


class PhysicsState(Message, frozen=True, tag="PhysicsState/1"):
    """The physical manikin at ``tick`` (after the tick's ``substeps`` physics steps)."""

    substeps: int
    points: list[PointState]
    guides: list[GuideState]
    tools: dict[str, Pose]
    contacts: int  # contact rows with the environment at the last step
    self_contacts: int  # self-contact rows at the last step
    contact_force_n: float  # sum of the contact multipliers at the last step [N]
    obstacle_distance_m: dict[str, float]  # smallest signed distance of the skin to each obstacle over the tick's steps [m]
    self_distance_m: float  # smallest distance between self-collision pairs over the tick's steps [m] (-1: none checked)
    max_penetration_m: float  # deepest penetration over the tick's steps (0 when none) [m]
    active_limits: list[str]  # joints held at a limit at the last step
    limit_violations: int  # joint coordinates outside their limits after the tick's steps (must stay 0)
    energy: Energy

    def __post_init__(self) -> None:
        _finite("obstacle_distance_m", tuple(self.obstacle_distance_m.values()))


class FeasibilityWarning(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """A control point off its target for longer than the feasibility horizon."""

    point: str
    frame: str
    position_error_m: float  # [m]
    orientation_error_rad: float  # [rad]
    exceeded_for_s: float  # [s] above tolerance without a break
    since_tick: int  # the first tick of that stretch


class Feasibility(Message, frozen=True, tag="Feasibility/1"):
    """The feasibility warnings in force at ``tick`` (empty: every control point follows its target)."""

    warnings: list[FeasibilityWarning]
