"""The 22 Imazu (1987) encounter problems (Sawada et al. 2021, Table 4), scaled to the Viknes 830.

The table is package data, ``sb3_colregs/data/imazu.json`` (source and fields: ``docs/reference/imazu.md``).
"""

from __future__ import annotations

import json
import math
from functools import lru_cache
from importlib import resources
from typing import Any

import numpy as np

from sb3_colregs.scenarios._common import check_positive, own_ship, target
from sb3_colregs.units import NM, wrap_to_pi
from sb3_colregs.world.spec import DEFAULT_AREA, ScenarioSpec

__all__ = ["IMAZU_UNCERTAIN", "imazu"]


@lru_cache(maxsize=1)
def _imazu_table() -> dict[str, Any]:
    return json.loads(resources.files("sb3_colregs.data").joinpath("imazu.json").read_text())


#: Cases whose Table-4 transcription duplicates another case (``imazu.json`` known_issues).
IMAZU_UNCERTAIN: tuple[int, ...] = (8, 12, 22)


def imazu(
    rng: np.random.Generator,
    case: int | None = None,
    variant: str = "table",
    own_speed: float = 5.0,
    radius: float = 4000.0,
    target_class: str = "viknes830",
    vessel_class: str = "viknes830",
) -> ScenarioSpec:
    """One of the 22 Imazu problems, scaled to the Viknes 830 and the 10 km area.

    Scaling: the published geometry has the own ship 6 nm south of the collision point at 12 kn (30 min
    to collision); only relative geometry and speed ratios matter, so positions are scaled by
    ``radius / 6 nm`` about the area centre (5000, 5000) and every speed by ``own_speed / 12 kn``. With
    the defaults (4 km, 5 m/s) the own ship starts at (1000, 5000) heading 000° with goal (9000, 5000);
    every target is on a collision course reaching the centre at t = radius / own_speed = 800 s (the
    0.7-ratio ships start at 4.2 nm × scale); initial ranges are up to 8 km, so the encounters begin
    outside the small-craft r_colregs (2.5 km).

    Cases 8, 12 and 22 (:data:`IMAZU_UNCERTAIN`): as transcribed, Table 4 repeats cases 5, 6 and 15.
    ``variant="table"`` (default) keeps the transcription as published (reproducible against the cited
    source); ``variant="alternate"`` uses the file's first ``alternates_not_authoritative`` entry for
    those cases (8: head-on + port crosser, NTNU; 12: three ships 180/315/350, TUD_RL; 22: 0s/270/330,
    KangHyoeun) so that all 22 are distinct. Other cases are the same in both variants.

    :param rng: draws the case when ``case`` is None (otherwise unused).
    :param case: 1–22, or None for a uniformly random case.
    :param variant: ``"table"`` or ``"alternate"``.
    :param own_speed: own speed in m/s.
    :param radius: own-ship distance to the collision point in m (≤ 4500 to fit the area).
    :return: the scenario named ``imazu-<case>``; ``time_limit`` = 3 × radius / own_speed.
    """
    if case is None:
        case = int(rng.integers(1, 23))
    if isinstance(case, bool) or not isinstance(case, (int, np.integer)) or not 1 <= case <= 22:
        raise ValueError(f"case: must be an int in 1..22 or None, got {case!r}")
    if variant not in ("table", "alternate"):
        raise ValueError(f"variant: must be 'table' or 'alternate', got {variant!r}")
    own_speed = check_positive("own_speed", own_speed)
    radius = check_positive("radius", radius)
    if radius > 4500.0:
        raise ValueError(f"radius: must be <= 4500 m to fit the 10 km area, got {radius:g}")
    table = _imazu_table()
    entry = next(c for c in table["cases"] if c["case"] == case)
    rows = entry["targets"]
    if variant == "alternate" and entry.get("alternates_not_authoritative"):
        rows = entry["alternates_not_authoritative"][0]["targets"]
    conv = table["conventions"]
    os_kn = float(conv["own_ship"]["speed_kn"])
    scale = radius / (abs(float(conv["own_ship"]["north_nm"])) * NM)  # metres per published metre
    centre = np.array([5000.0, 5000.0])
    start = centre + scale * NM * np.array([conv["own_ship"]["north_nm"], conv["own_ship"]["east_nm"]])
    goal = centre + scale * NM * np.array([conv["own_ship_goal"]["north_nm"], conv["own_ship_goal"]["east_nm"]])
    targets = []
    for k, row in enumerate(rows):
        pos = centre + scale * NM * np.array([row["north_nm"], row["east_nm"]], dtype=float)
        speed = own_speed * float(row["speed_kn"]) / os_kn
        course = float(wrap_to_pi(math.radians(row["course_deg"])))
        targets.append(target(f"ts{k + 1}", pos, course, speed, target_class))
    return ScenarioSpec(
        name=f"imazu-{case}",
        own_ship=own_ship(start, goal, own_speed, vessel_class),
        area=DEFAULT_AREA,
        targets=targets,
        time_limit=3.0 * radius / own_speed,
    )
