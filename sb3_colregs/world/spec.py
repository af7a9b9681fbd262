"""Scenario specifications: typed, validated dataclasses plus a YAML/JSON file format.

Inside the program everything is SI (``docs/design.md``): NED metres, radians wrapped to [-π, π), m/s, s.
The file format keeps metres and seconds but writes angles in degrees and speeds with an explicit
unit key, because that is what people type by hand.

File schema (YAML or JSON, chosen by the suffix ``.yaml``/``.yml``/``.json``). Lengths in metres,
times in seconds; ``*_deg`` in compass degrees (0 = north, clockwise); a speed is given by exactly one
of ``speed_mps`` or ``speed_kn`` (1 kn = 1852/3600 m/s); the uniform current by exactly one of
``uniform_mps`` or ``uniform_kn`` as ``[north, east]``. Optional keys are marked with their default::

    name: demo-crossing                # required, non-empty string
    area: [0, 10000, 0, 10000]         # [north_min, north_max, east_min, east_max], default shown
    resolution: 25.0                   # chart grid cell size, default 25
    time_limit: 1800.0                 # episode limit in s, or null (default null: the env decides)
    current:                           # default: no current
      uniform_mps: [0.2, -0.1]
      vortices:
        - {north: 5000, east: 4000, circulation: 2000.0, core_radius: 400.0}   # Γ in m²/s
    islands:                           # default: none
      - vertices: [[3000, 3000], [3000, 3600], [3500, 3300]]
    own_ship:
      vessel_class: viknes830          # default viknes830
      start: [1000, 5000]
      heading_deg: 0.0
      speed_mps: 5.0                   # or speed_kn
      goal: [9000, 5000]
    targets:                           # default: none
      - name: ts1
        vessel_class: viknes830        # default viknes830
        north: 7400
        east: 5000
        course_deg: 180.0
        speed_kn: 9.72
        behaviour: constant            # constant | waypoints | give_way | erratic (default constant)
        waypoints: [[6000, 5000]]      # list of [north, east]; required for "waypoints", default null
        behaviour_params: {}           # numbers passed to the traffic behaviour, default {}

Loading validates the whole file before any object is built and raises ``ValueError`` naming the
field path, e.g. ``targets[2].speed_kn: must be >= 0, got -3``: unknown keys, wrong types, NaN/inf,
negative speeds, speeds above the vessel class's top speed ``U_max`` (a ``speed`` behaviour parameter
too), unknown vessel classes or behaviours, an own-ship start or goal (or a target start) outside the
area or on land. The dataclasses run the same checks on their SI fields when built in code, so a
:class:`ScenarioSpec` that exists is a valid one. Saving a spec read from a file and loading it again
gives an equal spec, bit for bit (``tests/test_properties_scenarios.py``).
"""

from __future__ import annotations

import json
import math
import reprlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from scipy.spatial import cKDTree
from shapely.geometry import Polygon

from sb3_colregs.units import KNOT, wrap_to_pi
from sb3_colregs.world.current import Vortex
from sb3_colregs.world.traffic import KINDS, BehaviourSpec
from sb3_colregs.world.vessel import VESSEL_CLASSES

#: Target behaviours understood by :class:`sb3_colregs.world.traffic.Traffic`.
BEHAVIOURS: tuple[str, ...] = KINDS
#: Largest chart grid accepted (cells); a 10 km area at 5 m is 4e6 cells.
MAX_GRID_CELLS: int = 16_000_000
DEFAULT_AREA: tuple[float, float, float, float] = (0.0, 10000.0, 0.0, 10000.0)
#: Largest episode time limit accepted (s): 10 days of simulated time. Beyond it a 1 s decision step
#: would be a run of 10⁶ steps and more; a larger value is a typo, not an experiment.
MAX_TIME_LIMIT: float = 864_000.0

Point = tuple[float, float]


def known_vessel_classes() -> tuple[str, ...]:
    """Names accepted as ``vessel_class`` (the keys of ``sb3_colregs.world.vessel.VESSEL_CLASSES``)."""
    return tuple(VESSEL_CLASSES)


# ----------------------------------------------------------------------------- scalar checks
_REPR = reprlib.Repr()
_REPR.maxlevel, _REPR.maxlist, _REPR.maxtuple, _REPR.maxdict = 3, 8, 8, 8
_REPR.maxstring, _REPR.maxlong, _REPR.maxother = 80, 80, 80


def _show(value: Any) -> str:
    """A short repr for error messages: long strings, lists and digit runs are cut, and a value whose repr
    itself fails (an int of more than ``sys.get_int_max_str_digits()`` digits) is shown by its type."""
    try:
        return _REPR.repr(value)
    except Exception:  # an error message must never raise
        return f"<{type(value).__name__}>"


def _digits(value: int) -> str:
    """'400 digits', or an estimate where Python refuses to print the int."""
    try:
        return f"{len(str(value))} digits"
    except ValueError:  # more than sys.get_int_max_str_digits() digits
        return f"about {int(abs(value).bit_length() * math.log10(2.0)) + 1} digits"


def _finite(path: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{path}: must be a number, got {_show(value)} ({type(value).__name__})")
    try:
        value = float(value)
    except OverflowError:  # a huge int (YAML reads 400 digits as an int) does not fit a float
        raise ValueError(f"{path}: must be a finite number, got an integer of {_digits(value)}") from None
    if not math.isfinite(value):
        raise ValueError(f"{path}: must be finite, got {value}")
    return value


def _nonneg(path: str, value: Any) -> float:
    value = _finite(path, value)
    if value < 0.0:
        raise ValueError(f"{path}: must be >= 0, got {value:g}")
    return value


def _positive(path: str, value: Any) -> float:
    value = _finite(path, value)
    if value <= 0.0:
        raise ValueError(f"{path}: must be > 0, got {value:g}")
    return value


def _point(path: str, value: Any) -> Point:
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, (Sequence, np.ndarray)) or len(value) != 2:
        raise ValueError(f"{path}: must be a pair [north, east], got {_show(value)}")
    return (_finite(f"{path}[0]", value[0]), _finite(f"{path}[1]", value[1]))


def _points(path: str, value: Any, min_len: int) -> list[Point]:
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, (Sequence, np.ndarray)):
        raise ValueError(f"{path}: must be a list of [north, east] pairs, got {_show(value)}")
    if len(value) < min_len:
        raise ValueError(f"{path}: needs at least {min_len} points, got {len(value)}")
    return [_point(f"{path}[{i}]", p) for i, p in enumerate(value)]


def _name(path: str, value: Any) -> str:
    if not isinstance(value, str) or not value.strip():
        raise ValueError(f"{path}: must be a non-empty string, got {_show(value)}")
    return value


def _choice(path: str, value: Any, allowed: Sequence[str]) -> str:
    if not isinstance(value, str) or value not in allowed:
        raise ValueError(f"{path}: must be one of {list(allowed)}, got {_show(value)}")
    return value


def _params(path: str, value: Any) -> dict[str, float]:
    if not isinstance(value, Mapping):
        raise ValueError(f"{path}: must be a mapping of name -> number, got {_show(value)}")
    out: dict[str, float] = {}
    for key, v in value.items():
        if not isinstance(key, str):
            raise ValueError(f"{path}: keys must be strings, got {_show(key)}")
        out[key] = _finite(f"{path}.{key}", v)
    return out


def _within_class(path: str, speed: float, vessel_class: str) -> float:
    """The speed, or an error when the vessel class cannot sail that fast through the water."""
    u_max = VESSEL_CLASSES[vessel_class].U_max
    if speed > u_max:
        raise ValueError(f"{path}: {speed:g} m/s is above the {vessel_class} top speed U_max = {u_max:g} m/s")
    return speed


# ----------------------------------------------------------------------------- dataclasses
@dataclass
class OwnShipSpec:
    """The own ship (OS): initial state and mission.

    :param start: initial position (north, east) in m.
    :param heading: initial heading in rad (wrapped to [-π, π)).
    :param speed: initial speed through water in m/s (>= 0).
    :param goal: goal position (north, east) in m.
    :param vessel_class: key of ``VESSEL_CLASSES``.
    """

    start: Point
    heading: float
    speed: float
    goal: Point
    vessel_class: str = "viknes830"

    def __post_init__(self) -> None:
        self.start = _point("start", self.start)
        self.goal = _point("goal", self.goal)
        self.heading = float(wrap_to_pi(_finite("heading", self.heading)))
        self.speed = _nonneg("speed", self.speed)
        self.vessel_class = _choice("vessel_class", self.vessel_class, known_vessel_classes())
        self.speed = _within_class("speed", self.speed, self.vessel_class)
        if math.hypot(self.goal[0] - self.start[0], self.goal[1] - self.start[1]) < 1.0:
            raise ValueError(f"goal: must differ from start (at least 1 m apart), got {list(self.goal)}")


@dataclass
class TargetSpec:
    """A target ship (TS): initial state and behaviour.

    :param name: unique name within the scenario.
    :param vessel_class: key of ``VESSEL_CLASSES``.
    :param north: initial north position in m.
    :param east: initial east position in m.
    :param course: initial course in rad (the heading; with current the ground course differs).
    :param speed: initial speed through water in m/s (>= 0).
    :param behaviour: one of :data:`BEHAVIOURS`.
    :param waypoints: (north, east) route for "waypoints" (required there, optional otherwise).
    :param behaviour_params: behaviour parameters, numbers only; names and ranges are those of
        :class:`sb3_colregs.world.traffic.BehaviourSpec` (e.g. ``turn_deg`` for ``give_way``,
        ``mean_interval`` for ``erratic``; angles in rad or with the suffix ``_deg``).
    """

    name: str
    vessel_class: str
    north: float
    east: float
    course: float
    speed: float
    behaviour: str = "constant"
    waypoints: list[Point] | None = None
    behaviour_params: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.name = _name("name", self.name)
        self.vessel_class = _choice("vessel_class", self.vessel_class, known_vessel_classes())
        self.north = _finite("north", self.north)
        self.east = _finite("east", self.east)
        self.course = float(wrap_to_pi(_finite("course", self.course)))
        self.speed = _within_class("speed", _nonneg("speed", self.speed), self.vessel_class)
        self.behaviour = _choice("behaviour", self.behaviour, BEHAVIOURS)
        if self.waypoints is not None:
            self.waypoints = _points("waypoints", self.waypoints, 1)
            if self.behaviour not in ("waypoints", "give_way"):
                raise ValueError(
                    f"waypoints: only allowed for behaviours 'waypoints' and 'give_way', not {self.behaviour!r}"
                )
        elif self.behaviour == "waypoints":
            raise ValueError("waypoints: required (>= 1 point) for behaviour 'waypoints'")
        self.behaviour_params = _params("behaviour_params", self.behaviour_params)
        try:  # the traffic module owns the parameter names and ranges of each behaviour
            behaviour = self.behaviour_spec()
        except ValueError as exc:
            raise ValueError(f"behaviour_params: {exc}") from None
        if "speed" in self.behaviour_params:  # a commanded speed above U_max would be saturated without a word
            _within_class("behaviour_params.speed", behaviour.get("speed", 0.0), self.vessel_class)

    def behaviour_spec(self) -> BehaviourSpec:
        """The :class:`~sb3_colregs.world.traffic.BehaviourSpec` of this target."""
        return BehaviourSpec(kind=self.behaviour, waypoints=self.waypoints, params=dict(self.behaviour_params))

    @property
    def position(self) -> Point:
        """Initial (north, east) in m."""
        return (self.north, self.east)


@dataclass
class IslandSpec:
    """An island: a simple polygon (north, east) in m, at least 3 vertices, non-zero area."""

    vertices: list[Point]

    def __post_init__(self) -> None:
        self.vertices = _points("vertices", self.vertices, 3)
        poly = Polygon(self.vertices)
        if not poly.is_valid or poly.area <= 0.0:
            raise ValueError(f"vertices: must form a simple polygon with area > 0 ({shapely.is_valid_reason(poly)})")

    def polygon(self) -> Polygon:
        """The island as a shapely polygon."""
        return Polygon(self.vertices)


@dataclass
class CurrentSpec:
    """Ocean current: uniform (north, east) m/s plus vortices."""

    uniform: Point = (0.0, 0.0)
    vortices: list[Vortex] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.uniform = _point("uniform", self.uniform)
        for i, v in enumerate(self.vortices):
            if not isinstance(v, Vortex):
                raise ValueError(f"vortices[{i}]: must be a Vortex, got {type(v).__name__}")


@dataclass
class ScenarioSpec:
    """A complete scenario: area, chart, current, own ship and targets.

    :param name: scenario name (reports, file names).
    :param area: (north_min, north_max, east_min, east_max) in m.
    :param islands: island polygons.
    :param current: current field.
    :param own_ship: the own ship.
    :param targets: target ships (names unique).
    :param time_limit: episode time limit in s, or None (the consumer chooses).
    :param resolution: chart grid cell size in m.
    """

    name: str
    own_ship: OwnShipSpec
    area: tuple[float, float, float, float] = DEFAULT_AREA
    islands: list[IslandSpec] = field(default_factory=list)
    current: CurrentSpec = field(default_factory=CurrentSpec)
    targets: list[TargetSpec] = field(default_factory=list)
    time_limit: float | None = None
    resolution: float = 25.0

    def __post_init__(self) -> None:
        self.name = _name("name", self.name)
        if (
            isinstance(self.area, (str, Mapping))
            or not isinstance(self.area, (Sequence, np.ndarray))
            or len(self.area) != 4
        ):
            raise ValueError(f"area: must be [north_min, north_max, east_min, east_max], got {_show(self.area)}")
        area = tuple(_finite(f"area[{i}]", a) for i, a in enumerate(self.area))
        if not (area[0] < area[1] and area[2] < area[3]):
            raise ValueError(f"area: need north_min < north_max and east_min < east_max, got {list(area)}")
        self.area = area  # type: ignore[assignment]
        self.resolution = _positive("resolution", self.resolution)
        if not (math.isfinite(area[1] - area[0]) and math.isfinite(area[3] - area[2])):
            raise ValueError(f"area: the extent overflows a float, got {list(area)}")
        rows, cols = (area[1] - area[0]) / self.resolution, (area[3] - area[2]) / self.resolution
        if not rows * cols < 1e18:  # inf for a subnormal resolution (math.ceil would overflow), or digits galore
            raise ValueError(f"resolution: {self.resolution:g} m gives more than {MAX_GRID_CELLS} grid cells over the "
                             f"area {list(area)} (use a coarser resolution)")
        cells = math.ceil(rows) * math.ceil(cols)
        if cells > MAX_GRID_CELLS:
            raise ValueError(
                f"resolution: gives {cells} grid cells, must give <= {MAX_GRID_CELLS} (use a coarser resolution)"
            )
        if self.time_limit is not None:
            self.time_limit = _positive("time_limit", self.time_limit)
            if self.time_limit > MAX_TIME_LIMIT:
                raise ValueError(f"time_limit: must be <= {MAX_TIME_LIMIT:g} s (10 days), got {self.time_limit:g}")
        for label, items, cls in (("islands", self.islands, IslandSpec), ("targets", self.targets, TargetSpec)):
            for i, item in enumerate(items):
                if not isinstance(item, cls):
                    raise ValueError(f"{label}[{i}]: must be a {cls.__name__}, got {type(item).__name__}")
        if not isinstance(self.own_ship, OwnShipSpec):
            raise ValueError(f"own_ship: must be an OwnShipSpec, got {type(self.own_ship).__name__}")
        if not isinstance(self.current, CurrentSpec):
            raise ValueError(f"current: must be a CurrentSpec, got {type(self.current).__name__}")
        seen: dict[str, int] = {}
        for i, t in enumerate(self.targets):  # a dict, not names[:i]: O(n) for 10⁵ targets
            if t.name in seen:
                raise ValueError(f"targets[{i}].name: duplicate name {t.name!r} (also targets[{seen[t.name]}])")
            seen[t.name] = i
        self._check_positions()
        self._check_separation()

    def _check_positions(self) -> None:
        n0, n1, e0, e1 = self.area
        box = shapely.box(n0, e0, n1, e1)
        for i, isl in enumerate(self.islands):
            if not isl.polygon().intersects(box):
                raise ValueError(f"islands[{i}].vertices: the island lies outside the area {list(self.area)}")
        land = shapely.union_all([isl.polygon() for isl in self.islands]) if self.islands else None
        checks = [("own_ship.start", self.own_ship.start), ("own_ship.goal", self.own_ship.goal)]
        checks += [(f"targets[{i}].north/east", t.position) for i, t in enumerate(self.targets)]
        checks += [(f"targets[{i}].waypoints[{k}]", w) for i, t in enumerate(self.targets)
                   for k, w in enumerate(t.waypoints or ())]
        for path, (n, e) in checks:
            if not (n0 <= n <= n1 and e0 <= e <= e1):
                raise ValueError(f"{path}: ({n:g}, {e:g}) is outside the area {list(self.area)}")
            if land is not None and shapely.intersects_xy(land, n, e):
                raise ValueError(f"{path}: ({n:g}, {e:g}) is on land")

    def _check_separation(self) -> None:
        """No two vessels start with touching hulls (they would collide at the first step)."""
        if not self.targets:
            return
        pos = np.array([self.own_ship.start] + [t.position for t in self.targets])
        half = 0.5 * np.array([VESSEL_CLASSES[self.own_ship.vessel_class].length]
                              + [VESSEL_CLASSES[t.vessel_class].length for t in self.targets])
        # Candidate pairs within the largest contact distance, then the exact per-pair test: O(n log n).
        for i, j in sorted(cKDTree(pos).query_pairs(2.0 * float(half.max()))):
            if math.hypot(*(pos[i] - pos[j])) < half[i] + half[j]:
                a = "own_ship.start" if i == 0 else f"targets[{i - 1}].north/east"
                raise ValueError(f"targets[{j - 1}].north/east: starts in contact with {a} "
                                 f"({math.hypot(*(pos[i] - pos[j])):.3g} m apart, hulls need {half[i] + half[j]:g} m)")

    # ------------------------------------------------------------------ conversions
    @property
    def n_vessels(self) -> int:
        """Own ship plus targets."""
        return 1 + len(self.targets)

    def island_polygons(self) -> list[Polygon]:
        """Islands as shapely polygons (for :class:`sb3_colregs.world.chart.Chart`)."""
        return [isl.polygon() for isl in self.islands]

    def to_dict(self) -> dict[str, Any]:
        """The file representation (degrees, ``speed_mps``), JSON/YAML-able plain types.

        ``from_dict(spec.to_dict()) == spec`` for every spec read from a file: the angles are written as the
        degrees that convert back to the same radians bit for bit (:func:`_file_degrees`), the other numbers
        are kept as they are.
        """
        os_ = self.own_ship
        return {
            "name": self.name,
            "area": [float(a) for a in self.area],
            "resolution": self.resolution,
            "time_limit": self.time_limit,
            "current": {
                "uniform_mps": list(self.current.uniform),
                "vortices": [
                    {"north": v.north, "east": v.east, "circulation": v.circulation, "core_radius": v.core_radius}
                    for v in self.current.vortices
                ],
            },
            "islands": [{"vertices": [list(p) for p in isl.vertices]} for isl in self.islands],
            "own_ship": {
                "vessel_class": os_.vessel_class,
                "start": list(os_.start),
                "heading_deg": _file_degrees(os_.heading),
                "speed_mps": os_.speed,
                "goal": list(os_.goal),
            },
            "targets": [
                {
                    "name": t.name,
                    "vessel_class": t.vessel_class,
                    "north": t.north,
                    "east": t.east,
                    "course_deg": _file_degrees(t.course),
                    "speed_mps": t.speed,
                    "behaviour": t.behaviour,
                    "waypoints": None if t.waypoints is None else [list(p) for p in t.waypoints],
                    "behaviour_params": dict(t.behaviour_params),
                }
                for t in self.targets
            ],
        }

    @classmethod
    def from_dict(cls, data: Any) -> ScenarioSpec:
        """Build from the file representation; see the module docstring for the schema.

        :raises ValueError: naming the field path of the first problem; nothing is built then.
        """
        return _parse_scenario(data)

    def save(self, path: str | Path) -> None:
        """Write as YAML (``.yaml``/``.yml``) or JSON (``.json``)."""
        path = Path(path)
        kind = _file_kind(path)
        data = self.to_dict()
        if kind == "json":
            path.write_text(json.dumps(data, indent=2) + "\n")
        else:
            import yaml

            path.write_text(yaml.safe_dump(data, sort_keys=False, default_flow_style=None))

    @classmethod
    def load(cls, path: str | Path) -> ScenarioSpec:
        """Read a YAML or JSON scenario file (by suffix) and validate it completely.

        :raises ValueError: for a bad suffix, unparsable text or any invalid field (path named).
        """
        path = Path(path)
        kind = _file_kind(path)
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError as exc:
            raise ValueError(f"{path}: not a UTF-8 text file ({exc.reason} at byte {exc.start})") from None
        try:
            data = json.loads(text, object_pairs_hook=_unique_keys) if kind == "json" else _load_yaml(text)
        except _DuplicateKeyError as exc:
            raise ValueError(f"{path}: {exc}") from None
        except Exception as exc:  # the parser's own exception types differ; report uniformly
            raise ValueError(f"{path}: cannot parse {kind.upper()}: {exc}") from exc
        return _parse_scenario(data)


class _DuplicateKeyError(ValueError):
    """A mapping names a key twice: the parsers would silently keep the last value."""


def _unique_keys(pairs: list[tuple[Any, Any]]) -> dict[Any, Any]:
    out: dict[Any, Any] = {}
    for key, value in pairs:
        if key in out:
            raise _DuplicateKeyError(f"duplicate key {key!r}")
        out[key] = value
    return out


def _load_yaml(text: str) -> Any:
    """``yaml.safe_load`` that refuses duplicate keys (PyYAML keeps the last one without a word)."""
    import yaml

    class _Loader(yaml.SafeLoader):
        pass

    def mapping(loader: yaml.SafeLoader, node: yaml.MappingNode) -> dict[Any, Any]:
        loader.flatten_mapping(node)
        out: dict[Any, Any] = {}
        for key_node, value_node in node.value:
            key = loader.construct_object(key_node, deep=True)
            if key in out:
                raise _DuplicateKeyError(f"duplicate key {key!r} (line {key_node.start_mark.line + 1})")
            out[key] = loader.construct_object(value_node, deep=True)
        return out

    _Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, mapping)
    return yaml.load(text, Loader=_Loader)  # a SafeLoader subclass: builds plain types only


def _file_kind(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix == ".json":
        return "json"
    if suffix in (".yaml", ".yml"):
        return "yaml"
    raise ValueError(f"path: suffix must be .yaml, .yml or .json, got {path.name!r}")


def _angle_from_file(degrees: float) -> float:
    """The radians a ``*_deg`` field is read as (the parser's conversion plus the dataclasses' wrap)."""
    return float(wrap_to_pi(math.radians(degrees)))


def _file_degrees(angle: float) -> float:
    """Degrees that read back (:func:`_angle_from_file`) as exactly ``angle`` (rad, wrapped).

    ``math.degrees`` alone is not enough: radians(degrees(a)) misses a by one ulp for ~4 % of the angles, and
    an angle one ulp below π reads back as −π. The converted value, its neighbours up to 8 ulps away and the
    same one turn either way are tried; every angle read from a file was found among them in 6·10⁵ tries
    (file values up to ±1e300°). An angle built in code that no float of degrees reaches (~0.5 % of them) is
    written as ``math.degrees(angle)`` and reads back one ulp off.
    """
    first = math.degrees(angle)
    for turn in (0.0, 360.0, -360.0):
        up = down = first + turn
        if _angle_from_file(up) == angle:
            return up
        for _ in range(8):
            up, down = math.nextafter(up, math.inf), math.nextafter(down, -math.inf)
            if _angle_from_file(up) == angle:
                return up
            if _angle_from_file(down) == angle:
                return down
    return first


# ----------------------------------------------------------------------------- file parser
def _mapping(path: str, value: Any, required: set[str], optional: set[str]) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise ValueError(f"{path or 'scenario'}: must be a mapping, got {type(value).__name__}")
    prefix = f"{path}." if path else ""
    for key in value:
        if key not in required and key not in optional:
            name = key if isinstance(key, str) else _show(key)
            raise ValueError(f"{prefix}{name}: unknown key (allowed: {sorted(required | optional)})")
    for key in sorted(required):
        if key not in value:
            raise ValueError(f"{prefix}{key}: required key missing")
    return value


def _speed(path: str, d: Mapping[str, Any], vessel_class: str) -> float:
    """The speed of ``speed_mps`` or ``speed_kn`` in m/s, within the class's top speed (the error names the key)."""
    keys = [k for k in ("speed_mps", "speed_kn") if k in d]
    if len(keys) != 1:
        raise ValueError(f"{path}.speed_mps: give exactly one of speed_mps or speed_kn, got {keys or 'none'}")
    key = keys[0]
    value = _nonneg(f"{path}.{key}", d[key])
    speed = value * KNOT if key == "speed_kn" else value
    u_max = VESSEL_CLASSES[vessel_class].U_max
    if speed > u_max:
        given = f"{value:g} kn ({speed:g} m/s)" if key == "speed_kn" else f"{value:g} m/s"
        raise ValueError(f"{path}.{key}: {given} is above the {vessel_class} top speed U_max = {u_max:g} m/s "
                         f"({u_max / KNOT:g} kn)")
    return speed


def _sub(path: str, builder: Any, **kwargs: Any) -> Any:
    """Run a dataclass constructor; prefix its field-level errors with the file path."""
    try:
        return builder(**kwargs)
    except ValueError as exc:
        raise ValueError(f"{path}.{exc}") from None


def _parse_scenario(data: Any) -> ScenarioSpec:
    d = _mapping("", data, {"name", "own_ship"}, {"area", "resolution", "time_limit", "current", "islands", "targets"})
    name = _name("name", d["name"])
    area = d.get("area", list(DEFAULT_AREA))
    if isinstance(area, (str, Mapping)) or not isinstance(area, Sequence) or len(area) != 4:
        raise ValueError(f"area: must be [north_min, north_max, east_min, east_max], got {_show(area)}")
    area = tuple(_finite(f"area[{i}]", a) for i, a in enumerate(area))
    resolution = _positive("resolution", d.get("resolution", 25.0))
    time_limit = d.get("time_limit")
    time_limit = None if time_limit is None else _positive("time_limit", time_limit)

    cur = _mapping("current", d.get("current", {}), set(), {"uniform_mps", "uniform_kn", "vortices"})
    if "uniform_mps" in cur and "uniform_kn" in cur:
        raise ValueError("current.uniform_mps: give at most one of uniform_mps or uniform_kn")
    if "uniform_kn" in cur:
        un, ue = _point("current.uniform_kn", cur["uniform_kn"])
        uniform = (un * KNOT, ue * KNOT)
    else:
        uniform = _point("current.uniform_mps", cur.get("uniform_mps", (0.0, 0.0)))
    vortices = []
    for i, v in enumerate(_list("current.vortices", cur.get("vortices", []))):
        p = f"current.vortices[{i}]"
        v = _mapping(p, v, {"north", "east", "circulation", "core_radius"}, set())
        numbers = {k: _finite(f"{p}.{k}", v[k]) for k in ("north", "east", "circulation")}
        numbers["core_radius"] = _positive(f"{p}.core_radius", v["core_radius"])
        vortices.append(_sub(p, Vortex, **numbers))
    current = CurrentSpec(uniform=uniform, vortices=vortices)

    islands = []
    for i, isl in enumerate(_list("islands", d.get("islands", []))):
        p = f"islands[{i}]"
        isl = _mapping(p, isl, {"vertices"}, set())
        islands.append(_sub(p, IslandSpec, vertices=_points(f"{p}.vertices", isl["vertices"], 3)))

    o = _mapping("own_ship", d["own_ship"], {"start", "heading_deg", "goal"}, {"vessel_class", "speed_mps", "speed_kn"})
    own_class = _choice("own_ship.vessel_class", o.get("vessel_class", "viknes830"), known_vessel_classes())
    own = _sub(
        "own_ship",
        OwnShipSpec,
        start=_point("own_ship.start", o["start"]),
        heading=math.radians(_finite("own_ship.heading_deg", o["heading_deg"])),
        speed=_speed("own_ship", o, own_class),
        goal=_point("own_ship.goal", o["goal"]),
        vessel_class=own_class,
    )

    targets = []
    for i, t in enumerate(_list("targets", d.get("targets", []))):
        p = f"targets[{i}]"
        t = _mapping(
            p,
            t,
            {"name", "north", "east", "course_deg"},
            {"vessel_class", "speed_mps", "speed_kn", "behaviour", "waypoints", "behaviour_params"},
        )
        wps = t.get("waypoints")
        ts_class = _choice(f"{p}.vessel_class", t.get("vessel_class", "viknes830"), known_vessel_classes())
        targets.append(
            _sub(
                p,
                TargetSpec,
                name=_name(f"{p}.name", t["name"]),
                vessel_class=ts_class,
                north=_finite(f"{p}.north", t["north"]),
                east=_finite(f"{p}.east", t["east"]),
                course=math.radians(_finite(f"{p}.course_deg", t["course_deg"])),
                speed=_speed(p, t, ts_class),
                behaviour=_choice(f"{p}.behaviour", t.get("behaviour", "constant"), BEHAVIOURS),
                waypoints=None if wps is None else _points(f"{p}.waypoints", wps, 1),
                behaviour_params=_params(f"{p}.behaviour_params", t.get("behaviour_params", {})),
            )
        )
    return ScenarioSpec(
        name=name,
        own_ship=own,
        area=area,  # type: ignore[arg-type]
        islands=islands,
        current=current,
        targets=targets,
        time_limit=time_limit,
        resolution=resolution,
    )


def _list(path: str, value: Any) -> list[Any]:
    if value is None:
        return []
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, Sequence):
        raise ValueError(f"{path}: must be a list, got {type(value).__name__}")
    return list(value)
