"""The win / loss / draw rules of the team tasks, judged after every world step.

Each step, after the world step, in this order:

1. *Out of play.* A team ship in a collision with any vessel (hull circles touch, ``World.collided_pairs``),
   aground, or off the chart is out of play (status ``collided`` / ``grounded`` / ``out_of_area``): it stops
   (speed command U_min) and stays afloat as an obstacle.
2. *Captures.* Every active red ship within ``capture_radius`` of an active blue ship is captured.
3. *Task events*: area defense — an active attacker inside the zone (distance to its centre <= the radius) is a
   *breach*; escort — an active attacker within ``strike_radius`` of the escorted ship, or a team ship's hull
   touching it, is a *strike* (a blue ship's touch counts the same: the escort rammed its charge), and the escorted
   ship inside ``arrival_radius`` of its destination has *arrived*; pursuit–evasion — an active evader
   ``escape_radius`` or farther from the arena centre has *escaped* (status ``escaped``).
4. *Outcome* (:func:`judge`, blue's point of view; red's is the mirror), the first that applies: a ship of a team
   in a collision with a *neutral* vessel this step — that team has not won: it loses (both teams: a draw)
   (``"neutral_collision"``); escort: the escorted ship touched by a neutral — draw; breach / strike / escape —
   loss; both teams out of play — draw; every red ship out of play or the escorted ship arrived — win; every blue
   ship out of play — loss; the time limit — draw (truncation).

Captures are judged before breaches and strikes, so an attacker captured in the step it would breach has not
breached. The escorted ship's contact with a neutral is tested at the samples (the world sweeps the collisions of
controlled ships only).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from sb3_colregs.teams.tasks import TeamLayout

__all__ = ["StepEvents", "apply_events", "judge"]

#: Task events that lose the game for blue.
_BLUE_LOSSES = ("zone_breached", "escorted_struck", "evader_escaped")


@dataclass
class StepEvents:
    """What happened in one step (rule steps 1–3).

    :param neutral_hit: per side, whether one of its active ships touched a neutral vessel.
    :param task_event: ``""`` or one of ``zone_breached``, ``escorted_struck``, ``escorted_neutral_collision``,
        ``escorted_arrived``, ``evader_escaped``.
    """

    neutral_hit: dict[str, bool] = field(default_factory=lambda: {"blue": False, "red": False})
    task_event: str = ""


def apply_events(world: object, layout: TeamLayout, status: list[str], collisions: np.ndarray,
                 neutral_collisions: np.ndarray, *, capture_radius: float, strike_radius: float,
                 arrival_radius: float, collision_margin: float) -> StepEvents:
    """Rule steps 1–3 after a world step: update ``status`` and the collision counters in place.

    :param world: the :class:`~sb3_colregs.world.world.World` (controlled rows = the team rows).
    :param layout: the episode's layout.
    :param status: per team row, its status (``"active"``, ...), updated in place.
    :param collisions: per team row, collisions so far (incremented in place).
    :param neutral_collisions: per team row, collisions with a neutral so far (incremented in place).
    :param capture_radius: m.
    :param strike_radius: m.
    :param arrival_radius: m.
    :param collision_margin: the world's collision margin, m (the escorted ship's contact test).
    """
    n_team = layout.n_blue + layout.n_red
    neutral = set(layout.neutrals)
    ev = StepEvents()
    touch: str | None = None
    was_active = [s == "active" for s in status]
    for i, j in world.collided_pairs:  # type: ignore[attr-defined]
        for a, b in ((i, j), (j, i)):
            if a < n_team and was_active[a]:
                collisions[a] += 1
                status[a] = "collided"
                side = "blue" if a < layout.n_blue else "red"
                if b in neutral:
                    neutral_collisions[a] += 1
                    ev.neutral_hit[side] = True
                if layout.escorted is not None and b == layout.escorted:
                    touch = side
    grounded, off = world.ship_grounded, world.ship_out_of_area  # type: ignore[attr-defined]
    for r in range(n_team):
        if status[r] == "active" and grounded[r]:
            status[r] = "grounded"
        elif status[r] == "active" and off[r]:
            status[r] = "out_of_area"
    pos = world.fleet.position  # type: ignore[attr-defined]
    blue = [r for r in layout.blue if status[r] == "active"]
    if blue:
        for r in layout.red:
            if status[r] == "active" and float(np.min(np.hypot(*(pos[blue] - pos[r]).T))) <= capture_radius:
                status[r] = "captured"
    red = [r for r in layout.red if status[r] == "active"]
    if layout.task == "area_defense":
        if any(float(np.hypot(*(pos[r] - layout.zone_centre))) <= layout.zone_radius for r in red):
            ev.task_event = "zone_breached"
    elif layout.task == "escort":
        e = layout.escorted
        if touch is not None or any(float(np.hypot(*(pos[r] - pos[e]))) <= strike_radius for r in red):
            ev.task_event = "escorted_struck"
        elif _escorted_neutral_contact(world, layout, collision_margin):
            ev.task_event = "escorted_neutral_collision"
        elif float(np.hypot(*(pos[e] - layout.escorted_goal))) <= arrival_radius:
            ev.task_event = "escorted_arrived"
    else:
        for r in red:
            if float(np.hypot(*(pos[r] - layout.escape_centre))) >= layout.escape_radius:
                status[r] = "escaped"
                ev.task_event = "evader_escaped"
    return ev


def _escorted_neutral_contact(world: object, layout: TeamLayout, margin: float) -> bool:
    """Hull circles of the escorted ship and a neutral touch now."""
    nr = np.array(layout.neutrals, dtype=np.intp)
    if not len(nr):
        return False
    e = layout.escorted
    pos, lengths = world.fleet.position, world.lengths  # type: ignore[attr-defined]
    d = np.hypot(*(pos[nr] - pos[e]).T)
    return bool(np.any(d < 0.5 * (lengths[nr] + lengths[e]) + margin))


def judge(ev: StepEvents, blue_out: bool, red_out: bool, time_up: bool) -> tuple[str | None, str]:
    """Rule step 4: ``(outcome, reason)`` from blue's point of view, ``(None, "")`` while the game goes on.

    :param ev: the step's events.
    :param blue_out: no blue ship is in play.
    :param red_out: no red ship is in play.
    :param time_up: the time limit is reached.
    """
    hit = ev.neutral_hit
    if hit["blue"] or hit["red"]:
        return ("draw" if hit["blue"] and hit["red"] else "loss" if hit["blue"] else "win"), "neutral_collision"
    if ev.task_event == "escorted_neutral_collision":
        return "draw", ev.task_event
    if ev.task_event in _BLUE_LOSSES:
        return "loss", ev.task_event
    if blue_out and red_out:
        return "draw", "both_out"
    if red_out or ev.task_event == "escorted_arrived":
        return "win", ev.task_event or "opponents_out"
    if blue_out:
        return "loss", "team_out"
    if time_up:
        return "draw", "time_limit"
    return None, ""
