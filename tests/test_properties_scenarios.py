"""Property-based tests (Hypothesis) of the scenario file format (issue "Nothing lost").

- Random *valid* documents in the schema of ``sb3_colregs/world/spec.py`` (area, resolution, time limit, current with
  vortices, islands, own ship, targets of every behaviour with their parameters, ints where people type ints) build
  a spec whose fields are the document's values converted by hand (knots, degrees), and the spec survives
  ``to_dict``/``save``/``load`` through YAML and JSON bit for bit.
- The same documents with *one* field broken (wrong type, NaN/inf, negative, out of range, unknown or missing key,
  huge ints, wrong nesting, duplicate names, contact, land, ...) are refused with a ``ValueError`` whose message
  starts with that field's path, from a dict and from YAML and JSON files alike; nothing but ``ValueError`` escapes.
- Random text and bytes (and valid files with random edits) through ``ScenarioSpec.load``: a spec or a ValueError.

The runs are deterministic (``derandomize=True``, no example database), so CI is reproducible.
"""

from __future__ import annotations

import copy
import functools
import json
import math
import re
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, reject, settings
from hypothesis import strategies as st

from sb3_colregs.scenarios import GENERATORS, generate
from sb3_colregs.world.spec import MAX_GRID_CELLS, MAX_TIME_LIMIT, ScenarioSpec

PROPS = settings(derandomize=True, database=None, deadline=None, print_blob=False,
                 suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much, HealthCheck.data_too_large])



def props(max_examples: int) -> settings:
    return settings(PROPS, max_examples=max_examples)


KN = 1852.0 / 3600.0  # m/s per knot, written out here (not the package's constant)
HALF_LENGTH = {"viknes830": 8.45 / 2.0, "mariner": 160.93 / 2.0}
U_MAX = {"viknes830": 10.0, "mariner": 20.0 * KN}
TOP_KEYS = {"name", "area", "resolution", "time_limit", "current", "islands", "own_ship", "targets"}
MAPPING_KEYS = {
    "current": {"uniform_mps", "uniform_kn", "vortices"},
    "vortex": {"north", "east", "circulation", "core_radius"},
    "island": {"vertices"},
    "own_ship": {"start", "heading_deg", "goal", "vessel_class", "speed_mps", "speed_kn"},
    "target": {"name", "north", "east", "course_deg", "vessel_class", "speed_mps", "speed_kn", "behaviour",
               "waypoints", "behaviour_params"},
}
REQUIRED = {"top": ("name", "own_ship"), "vortex": ("north", "east", "circulation", "core_radius"),
            "island": ("vertices",), "own_ship": ("start", "heading_deg", "goal"),
            "target": ("name", "north", "east", "course_deg")}


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    return tmp_path_factory.mktemp("scenario_properties")


def _refusal(load: Callable[[], Any]) -> str | None:
    """The message of the ValueError that ``load()`` raises, None when it succeeds; any other exception fails."""
    try:
        load()
    except ValueError as exc:
        return str(exc)
    except Exception as exc:  # the property: nothing but ValueError escapes
        raise AssertionError(f"{type(exc).__name__} escaped instead of a ValueError: {exc}") from exc
    return None


def _path(parts: tuple) -> str:
    """('targets', 1, 'speed_kn') -> 'targets[1].speed_kn' (the notation of the error messages)."""
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out


def _get(doc: Any, parts: tuple) -> Any:
    for p in parts:
        doc = doc[p]
    return doc


def _set(doc: Any, parts: tuple, value: Any) -> None:
    _get(doc, parts[:-1])[parts[-1]] = value


# ----------------------------------------------------------------------------- valid documents
@functools.cache
def _num(lo: float, hi: float) -> st.SearchStrategy:
    """A float in [lo, hi] or, where the range holds one, an int (people type ints in YAML)."""
    floats = st.floats(lo, hi, allow_nan=False, allow_infinity=False)
    if math.ceil(lo) <= math.floor(hi):
        return st.one_of(floats, st.integers(math.ceil(lo), math.floor(hi)))
    return floats


_UNIT, _CHOICE, _INDEX = st.floats(0.0, 1.0), st.integers(0, 9), st.integers(0, 2**40)


def _within(draw, lo: float, hi: float) -> float | int:
    """A number in [lo, hi] (ranges that depend on earlier draws): the ends, ints, floats, from fixed strategies
    (building a strategy per draw is what made the generation slow)."""
    kind = draw(_CHOICE)
    if kind == 0:
        return lo
    if kind == 1:
        return hi
    a, b = math.ceil(lo), math.floor(hi)
    if kind <= 4 and a <= b:
        return a + draw(_INDEX) % (b - a + 1)
    return min(hi, max(lo, lo + draw(_UNIT) * (hi - lo)))


def _positive(hi: float) -> st.SearchStrategy:
    return _num(1e-6, hi)


NAMES = st.text(min_size=1, max_size=12).filter(lambda s: s.strip() != "")
# Params per behaviour: value strategies inside the ranges of sb3_colregs.world.traffic (angles rad or *_deg).
_COURSE = {"course": _num(-10.0, 10.0), "course_deg": _num(-720.0, 720.0)}
_ROUTE = {"lookahead": _positive(5e3), "acceptance_radius": _positive(5e3)}
PARAMS = {
    "constant": {**_COURSE},
    "waypoints": {**_ROUTE},
    "give_way": {**_COURSE, **_ROUTE, "turn": _num(1e-3, math.pi / 2), "turn_deg": _num(1e-3, 90.0),
                 "clear_range": _positive(5e3)},
    "erratic": {**_COURSE, "mean_interval": _positive(1e4), "course_change": _num(1e-3, math.pi),
                "course_change_deg": _num(1e-3, 180.0), "speed_change": _num(0.0, 5.0), "turn_rate": _positive(1.0),
                "turn_rate_deg": _positive(30.0), "accel": _positive(3.0)},
}


@st.composite
def documents(draw) -> dict[str, Any]:
    """A valid scenario document; ``doc["_meta"]`` is not part of it (popped by the callers)."""
    doc: dict[str, Any] = {"name": draw(NAMES)}
    if draw(st.booleans()):
        n0, e0 = draw(_num(-1e6, 1e6)), draw(_num(-1e6, 1e6))
        area = [n0, n0 + draw(_num(2000.0, 1e5)), e0, e0 + draw(_num(2000.0, 1e5))]
        doc["area"] = area
    else:
        area = [0.0, 10000.0, 0.0, 10000.0]
    n0, n1, e0, e1 = (float(a) for a in area)
    ext_n, ext_e = n1 - n0, e1 - e0
    res_lo = max(0.5, 1.05 * math.sqrt(ext_n * ext_e / MAX_GRID_CELLS))
    if draw(st.booleans()) or math.ceil(ext_n / 25.0) * math.ceil(ext_e / 25.0) > MAX_GRID_CELLS:
        doc["resolution"] = draw(_num(res_lo, 4.0 * res_lo + 100.0))
    kind = draw(st.sampled_from(["absent", "null", "value"]))
    if kind != "absent":
        doc["time_limit"] = None if kind == "null" else draw(_num(1e-3, MAX_TIME_LIMIT))

    if draw(st.booleans()):
        current: dict[str, Any] = {}
        unit = draw(st.sampled_from([None, "uniform_mps", "uniform_kn"]))
        if unit:
            current[unit] = [draw(_num(-3.0, 3.0)), draw(_num(-3.0, 3.0))]
        if draw(st.booleans()):
            current["vortices"] = [
                {"north": draw(_num(-1e7, 1e7)), "east": draw(_num(-1e7, 1e7)),
                 "circulation": draw(_num(-1e5, 1e5)), "core_radius": draw(_num(1e-3, 1e4))}
                for _ in range(draw(st.integers(0, 2)))]
        doc["current"] = current

    # Islands: small triangles (vertices on a circle, arcs < 180° so the centre is inside) and rectangles.
    discs: list[tuple[float, float, float]] = []  # (north, east, radius of a disc holding the island)
    islands = []
    for _ in range(draw(st.integers(0, 2))):
        radius = float(_within(draw, 10.0, 0.04 * min(ext_n, ext_e)))
        cn = float(_within(draw, n0 + radius, n1 - radius))
        ce = float(_within(draw, e0 + radius, e1 - radius))
        if draw(st.booleans()):
            angles = [math.radians(120.0 * k + 50.0 * draw(_UNIT) - 25.0) for k in range(3)]
            vertices = [[cn + radius * math.cos(a), ce + radius * math.sin(a)] for a in angles]
        else:
            hn = float(_within(draw, 5.0, radius / math.sqrt(2.0)))
            he = float(_within(draw, 5.0, radius / math.sqrt(2.0)))
            vertices = [[cn - hn, ce - he], [cn - hn, ce + he], [cn + hn, ce + he], [cn + hn, ce - he]]
        islands.append({"vertices": vertices})
        discs.append((cn, ce, radius))
    if islands or draw(st.booleans()):
        doc["islands"] = islands

    def off_land(p: list) -> bool:
        return all(math.hypot(p[0] - n, p[1] - e) > 1.001 * r + 1.0 for n, e, r in discs)

    def water(ok: Callable[[list], bool] = lambda p: True) -> list:
        for _ in range(5):
            p = [_within(draw, n0, n1), _within(draw, e0, e1)]
            if off_land(p) and ok(p):
                return p
        reject()
        raise AssertionError  # not reached

    placed: list[tuple[list, str]] = []

    def clear_of_hulls(p: list, cls: str) -> bool:
        return all(math.hypot(float(p[0]) - float(q[0]), float(p[1]) - float(q[1]))
                   >= HALF_LENGTH[cls] + HALF_LENGTH[c] + 0.5 for q, c in placed)

    def speed(d: dict, cls: str) -> None:
        if draw(st.booleans()):
            d["speed_mps"] = draw(_num(0.0, U_MAX[cls]))
        else:
            d["speed_kn"] = draw(_num(0.0, U_MAX[cls] / KN * (1.0 - 1e-12)))

    own_cls = draw(st.sampled_from(["viknes830", "mariner"]))
    own: dict[str, Any] = {"start": water()}
    if own_cls != "viknes830" or draw(st.booleans()):
        own["vessel_class"] = own_cls
    own["heading_deg"] = draw(st.one_of(_num(-1e4, 1e4), st.floats(-1e12, 1e12)))
    speed(own, own_cls)
    start = own["start"]
    own["goal"] = water(lambda g: math.hypot(float(g[0]) - float(start[0]), float(g[1]) - float(start[1])) >= 1.5)
    doc["own_ship"] = own
    placed.append((own["start"], own_cls))

    targets = []
    for name in draw(st.lists(NAMES, unique=True, max_size=4)):
        cls = draw(st.sampled_from(["viknes830", "mariner"]))
        pos = water(lambda p, c=cls: clear_of_hulls(p, c))
        placed.append((pos, cls))
        t: dict[str, Any] = {"name": name, "north": pos[0], "east": pos[1],
                             "course_deg": draw(_num(-1e4, 1e4))}
        if cls != "viknes830" or draw(st.booleans()):
            t["vessel_class"] = cls
        speed(t, cls)
        behaviour = draw(st.sampled_from([None, "constant", "waypoints", "give_way", "erratic"]))
        if behaviour is not None:
            t["behaviour"] = behaviour
        behaviour = behaviour or "constant"
        if behaviour == "waypoints" or (behaviour == "give_way" and draw(st.booleans())):
            t["waypoints"] = [water() for _ in range(draw(st.integers(1, 3)))]
        elif draw(st.booleans()):
            t["waypoints"] = None
        if draw(st.booleans()):
            pool = PARAMS[behaviour]
            keys = draw(st.lists(st.sampled_from(sorted(pool)), unique=True, max_size=3))
            params = {}
            for key in keys:
                stem = key.removesuffix("_deg")
                if stem in params or f"{stem}_deg" in params:
                    continue  # an angle given in rad and in degrees is refused
                params[key] = draw(pool[key])
            if draw(st.booleans()):
                params["speed"] = draw(_num(0.0, U_MAX[cls]))
            t["behaviour_params"] = params
        targets.append(t)
    if targets or draw(st.booleans()):
        doc["targets"] = targets
    doc["_meta"] = {"own_class": own_cls, "discs": discs, "area": (n0, n1, e0, e1)}
    return doc


def _split(doc: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    doc = copy.deepcopy(doc)
    return doc, doc.pop("_meta")


def _same_angle(rad: float, degrees: float) -> bool:
    """rad (in [-π, π)) and degrees name the same direction; fmod in degrees is exact, the parser's radians of a
    large angle are not (relative error of a few ulps before the wrap)."""
    ref = math.radians(math.fmod(degrees, 360.0))
    diff = (rad - ref + math.pi) % (2.0 * math.pi) - math.pi
    return -math.pi <= rad < math.pi and abs(diff) <= 1e-15 + 1e-15 * abs(math.radians(degrees))


def _check_against_document(spec: ScenarioSpec, doc: dict[str, Any]) -> None:
    """The spec holds the document's values, converted by hand (defaults where a key is absent)."""
    assert spec.name == doc["name"]
    assert spec.area == tuple(float(a) for a in doc.get("area", (0, 10000, 0, 10000)))
    assert spec.resolution == float(doc.get("resolution", 25.0))
    assert spec.time_limit == (None if doc.get("time_limit") is None else float(doc["time_limit"]))
    cur = doc.get("current", {})
    kn = cur.get("uniform_kn")
    assert spec.current.uniform == (tuple(float(u) for u in cur.get("uniform_mps", (0.0, 0.0))) if kn is None else
                                    pytest.approx((kn[0] * KN, kn[1] * KN), rel=1e-15, abs=0.0))
    assert [(v.north, v.east, v.circulation, v.core_radius) for v in spec.current.vortices] == [
        (float(v["north"]), float(v["east"]), float(v["circulation"]), float(v["core_radius"]))
        for v in cur.get("vortices", [])]
    assert [isl.vertices for isl in spec.islands] == [
        [(float(p[0]), float(p[1])) for p in isl["vertices"]] for isl in doc.get("islands", [])]

    def speed(d: dict) -> float:
        return float(d["speed_mps"]) if "speed_mps" in d else d["speed_kn"] * KN

    o, os_ = doc["own_ship"], spec.own_ship
    assert os_.start == (float(o["start"][0]), float(o["start"][1]))
    assert os_.goal == (float(o["goal"][0]), float(o["goal"][1]))
    assert os_.vessel_class == o.get("vessel_class", "viknes830")
    assert os_.speed == pytest.approx(speed(o), rel=1e-15, abs=0.0) and os_.speed <= U_MAX[os_.vessel_class]
    assert _same_angle(os_.heading, o["heading_deg"])
    targets = doc.get("targets") or []
    assert len(spec.targets) == len(targets)
    for t, ts in zip(targets, spec.targets):
        assert (ts.name, ts.north, ts.east) == (t["name"], float(t["north"]), float(t["east"]))
        assert ts.vessel_class == t.get("vessel_class", "viknes830")
        assert ts.behaviour == t.get("behaviour", "constant")
        assert ts.speed == pytest.approx(speed(t), rel=1e-15, abs=0.0) and ts.speed <= U_MAX[ts.vessel_class]
        assert _same_angle(ts.course, t["course_deg"])
        wps = t.get("waypoints")
        assert ts.waypoints == (None if wps is None else [(float(p[0]), float(p[1])) for p in wps])
        assert ts.behaviour_params == {k: float(v) for k, v in t.get("behaviour_params", {}).items()}


@props(40)
@given(documents())
def test_valid_documents_round_trip_through_yaml_and_json(workdir, raw):
    doc, _ = _split(raw)
    spec = ScenarioSpec.from_dict(doc)
    _check_against_document(spec, doc)
    assert ScenarioSpec.from_dict(spec.to_dict()) == spec
    for suffix in (".yaml", ".yml", ".json"):
        path = workdir / f"round_trip{suffix}"
        spec.save(path)
        loaded = ScenarioSpec.load(path)
        assert loaded == spec, suffix
        assert loaded.to_dict() == spec.to_dict(), suffix
    # The hand-written document itself (ints, absent keys) reads the same from files. (Dumped as save does, with
    # non-ASCII escaped: PyYAML's allow_unicode=True writes U+0085 raw and reads it back as a line break.)
    (workdir / "doc.yaml").write_text(yaml.safe_dump(doc), encoding="utf-8")
    (workdir / "doc.json").write_text(json.dumps(doc), encoding="utf-8")
    assert ScenarioSpec.load(workdir / "doc.yaml") == spec
    assert ScenarioSpec.load(workdir / "doc.json") == spec


@props(15)
@given(generator=st.sampled_from(sorted(GENERATORS)), seed=st.integers(0, 2**32 - 1))
def test_generated_scenarios_survive_save_and_load(workdir, generator, seed):
    # Specs built in code: everything is kept bit for bit except the ~0.5 % of angles that no float of degrees
    # reaches (see _file_degrees); those come back within one ulp.
    spec = generate(generator, np.random.default_rng(seed))
    for suffix in (".yaml", ".json"):
        path = workdir / f"generated{suffix}"
        spec.save(path)
        loaded = ScenarioSpec.load(path)
        assert loaded.to_dict() == ScenarioSpec.from_dict(spec.to_dict()).to_dict()
        pairs = [(loaded.own_ship.heading, spec.own_ship.heading)] + [
            (a.course, b.course) for a, b in zip(loaded.targets, spec.targets)]
        assert all(abs(a - b) <= math.ulp(b) for a, b in pairs)
        exact = copy.deepcopy(loaded)
        exact.own_ship.heading = spec.own_ship.heading
        for a, b in zip(exact.targets, spec.targets):
            a.course = b.course
        assert exact == spec


# ----------------------------------------------------------------------------- one broken field
NOT_NUMBERS = [float("nan"), float("inf"), -float("inf"), "1.5", "north", True, False, None, [1.0], {"v": 1.0},
               10**400, -(10**400)]
NOT_MAPPINGS = [[1, 2], "text", 3, True, None]
NOT_LISTS = [{"a": 1}, "text", 3, True]
NOT_POINTS = [[1.0], [1.0, 2.0, 3.0], "ne", 5, {"north": 1, "east": 2}, None]

Expect = tuple[str, tuple[str, ...]]  # (regex the message must match at its start, substrings it must contain)


def _at(parts: tuple, *contains: str) -> Expect:
    return re.escape(_path(parts)) + ": ", contains


def _leaves(doc: dict[str, Any]) -> list[tuple[tuple, str]]:
    """Every number of the document with its kind: coord, any, pos, speed, param."""
    out: list[tuple[tuple, str]] = [(("area", i), "coord") for i in range(4) if "area" in doc]
    out += [((k,), "pos") for k in ("resolution", "time_limit") if doc.get(k) is not None]
    cur = doc.get("current", {})
    out += [(("current", k, i), "any") for k in ("uniform_mps", "uniform_kn") if k in cur for i in range(2)]
    for j, v in enumerate(cur.get("vortices", [])):
        out += [(("current", "vortices", j, k), "pos" if k == "core_radius" else "any") for k in v]
    for j, isl in enumerate(doc.get("islands", [])):
        out += [(("islands", j, "vertices", k, i), "coord") for k in range(len(isl["vertices"])) for i in range(2)]
    o = doc["own_ship"]
    out += [(("own_ship", k, i), "coord") for k in ("start", "goal") for i in range(2)]
    out += [(("own_ship", "heading_deg"), "any")] + [(("own_ship", k), "speed") for k in ("speed_mps", "speed_kn")
                                                     if k in o]
    for j, t in enumerate(doc.get("targets") or []):
        out += [(("targets", j, k), "coord") for k in ("north", "east")] + [(("targets", j, "course_deg"), "any")]
        out += [(("targets", j, k), "speed") for k in ("speed_mps", "speed_kn") if k in t]
        for k in range(len(t.get("waypoints") or [])):
            out += [(("targets", j, "waypoints", k, i), "coord") for i in range(2)]
        out += [(("targets", j, "behaviour_params", k), "param") for k in t.get("behaviour_params", {})]
    return out


def _mappings(doc: dict[str, Any]) -> list[tuple[tuple, str]]:
    out: list[tuple[tuple, str]] = [((), "top"), (("own_ship",), "own_ship")]
    if "current" in doc:
        out.append((("current",), "current"))
        out += [(("current", "vortices", j), "vortex") for j in range(len(doc["current"].get("vortices", [])))]
    out += [(("islands", j), "island") for j in range(len(doc.get("islands", [])))]
    out += [(("targets", j), "target") for j in range(len(doc.get("targets") or []))]
    return out


@st.composite
def broken(draw, raw: dict[str, Any]) -> tuple[Any, Expect, bool]:
    """One field of a valid document broken: (document, expected error, can go through YAML/JSON files)."""
    doc, meta = _split(raw)
    n0, n1, e0, e1 = meta["area"]
    targets = doc.get("targets") or []
    options = ["type", "negative", "unknown key", "missing key", "nesting", "point", "outside", "range", "names",
               "choice", "top level", "huge int", "area", "goal", "island"]
    if targets:
        options += ["target", "contact", "params"]
    if meta["discs"]:
        options.append("land")
    what = draw(st.sampled_from(options))

    if what in ("type", "huge int"):
        parts, kind = draw(st.sampled_from(_leaves(doc)))
        bad = draw(st.sampled_from([v for v in NOT_NUMBERS if not (v is None and parts == ("time_limit",))]))
        if what == "huge int":  # more digits than Python prints (sys.get_int_max_str_digits): a dict, no file
            bad = draw(st.sampled_from([10**5000, -(10**5000)]))
        _set(doc, parts, bad)
        return doc, _at(parts), what == "type"
    if what == "negative":
        signed = [(p, k) for p, k in _leaves(doc) if k in ("pos", "speed")]
        parts, kind = draw(st.sampled_from(signed))
        bad = -draw(st.floats(1e-9, 1e9)) if kind == "speed" else draw(st.sampled_from([0, 0.0, -1.0, -1e300]))
        _set(doc, parts, bad)
        return doc, _at(parts), True
    if what == "unknown key":
        parts, kind = draw(st.sampled_from(_mappings(doc)))
        allowed = TOP_KEYS if kind == "top" else MAPPING_KEYS[kind]
        key = draw(st.text(max_size=10).filter(lambda k: k not in allowed))
        _get(doc, parts)[key] = draw(st.sampled_from([1, "x", None, [1]]))
        return doc, (re.escape(_path((*parts, key))) + ": unknown key", ()), True
    if what == "missing key":
        parts, kind = draw(st.sampled_from([m for m in _mappings(doc) if m[1] in REQUIRED]))
        key = draw(st.sampled_from(REQUIRED[kind]))
        del _get(doc, parts)[key]
        return doc, (re.escape(_path((*parts, key))) + ": required key missing", ()), True
    if what == "nesting":
        places = [(m, NOT_MAPPINGS) for m, kind in _mappings(doc) if kind != "top"]
        places += [((k,), NOT_LISTS) for k in ("islands", "targets") if k in doc]
        places += [(("current", "vortices"), NOT_LISTS)] if "vortices" in doc.get("current", {}) else []
        places += [(("targets", j, "behaviour_params"), NOT_MAPPINGS) for j, t in enumerate(targets)
                   if "behaviour_params" in t]
        places += [(("islands", j, "vertices"), [*NOT_LISTS, []]) for j in range(len(doc.get("islands", [])))]
        places += [(("targets", j, "waypoints"), [*NOT_LISTS, []]) for j, t in enumerate(targets) if t.get("waypoints")]
        parts, bads = draw(st.sampled_from(places))
        _set(doc, parts, draw(st.sampled_from(bads)))
        return doc, _at(parts), True
    if what == "point":
        points = [("own_ship", "start"), ("own_ship", "goal")]
        points += [("current", k) for k in ("uniform_mps", "uniform_kn") if k in doc.get("current", {})]
        points += [("islands", j, "vertices", k) for j, isl in enumerate(doc.get("islands", []))
                   for k in range(len(isl["vertices"]))]
        points += [("targets", j, "waypoints", k) for j, t in enumerate(targets)
                   for k in range(len(t.get("waypoints") or []))]
        parts = draw(st.sampled_from(points))
        _set(doc, parts, draw(st.sampled_from(NOT_POINTS)))
        return doc, _at(parts, "must be a pair"), True
    if what == "outside":
        places = [("own_ship", "start"), ("own_ship", "goal")] + [
            ("targets", j, "waypoints", k) for j, t in enumerate(targets) for k in range(len(t.get("waypoints") or []))]
        far = draw(st.floats(1.0, 1e9))
        off = draw(st.sampled_from([[n1 + far, e0], [n0 - far, e1], [n0, e1 + far], [n1, e0 - far]]))
        if targets and draw(st.booleans()):
            j = draw(st.integers(0, len(targets) - 1))
            targets[j]["north"], targets[j]["east"] = off
            return doc, _at(("targets", j, "north/east"), "outside the area"), True
        parts = draw(st.sampled_from(places))
        _set(doc, parts, off)
        return doc, _at(parts, "outside the area"), True
    if what == "range":
        choices: list[tuple[tuple, Any]] = [
            (("resolution",), draw(st.sampled_from([5e-324, 1e-300, 1e-3]))),
            (("time_limit",), draw(st.sampled_from([MAX_TIME_LIMIT * (1 + 1e-12), 1e7, 1e300]))),
        ]
        o = doc["own_ship"]
        for parts, d, cls in [(("own_ship",), o, meta["own_class"])] + [
                (("targets", j), t, t.get("vessel_class", "viknes830")) for j, t in enumerate(targets)]:
            key = "speed_mps" if "speed_mps" in d else "speed_kn"
            top = U_MAX[cls] / (KN if key == "speed_kn" else 1.0)
            choices.append(((*parts, key), draw(st.sampled_from([top * (1 + 1e-9), top + 1.0, 1e300]))))
        parts, value = draw(st.sampled_from(choices))
        _set(doc, parts, value)
        return doc, _at(parts), True
    if what == "names":
        places = [("name",)] + [("targets", j, "name") for j in range(len(targets))]
        parts = draw(st.sampled_from(places))
        _set(doc, parts, draw(st.sampled_from(["", "  ", "\t\n", 7, None, ["a"], True])))
        return doc, _at(parts, "must be a non-empty string"), True
    if what == "choice":
        places = [("own_ship", "vessel_class")] + [("targets", j, k) for j in range(len(targets))
                                                   for k in ("vessel_class", "behaviour")]
        parts = draw(st.sampled_from(places))
        _set(doc, parts, draw(st.sampled_from(["titanic", "", "Constant", 1, None, ["viknes830"]])))
        return doc, _at(parts, "must be one of"), True
    if what == "top level":
        return draw(st.sampled_from([[doc], "scenario", 3, None, []])), ("scenario: must be a mapping", ()), True
    if what == "area":
        if draw(st.booleans()):
            doc["area"] = [n1, n0, e0, e1] if draw(st.booleans()) else [n0, n1, e1, e1]
            return doc, ("area: need north_min < north_max", ()), True
        doc["area"] = draw(st.sampled_from([[n0, n1, e0], [n0, n1, e0, e1, 0.0], "0000", {"n": n0}, 5]))
        return doc, ("area: must be \\[north_min", ()), True
    if what == "goal":
        doc["own_ship"]["goal"] = list(doc["own_ship"]["start"])
        return doc, _at(("own_ship", "goal"), "must differ from start"), True
    if what == "island":
        islands = doc.setdefault("islands", [])
        shape = draw(st.sampled_from(["collinear", "two points", "outside", "bow tie"]))
        a, b = n0 + 1.0, e0 + 1.0
        vertices = {"collinear": [[a, b], [a, b + 1.0], [a, b + 2.0]], "two points": [[a, b], [a + 5.0, b]],
                    "outside": [[n1 + 10.0, e0], [n1 + 10.0, e0 + 50.0], [n1 + 60.0, e0]],
                    "bow tie": [[a, b], [a + 10.0, b + 10.0], [a, b + 10.0], [a + 10.0, b]]}[shape]
        k = draw(st.integers(0, len(islands)))
        islands.insert(k, {"vertices": vertices})
        return doc, _at(("islands", k, "vertices")), True
    if what == "land":
        cn, ce, _ = draw(st.sampled_from(meta["discs"]))
        places = [("own_ship", "start"), ("own_ship", "goal")] + [
            ("targets", j, "waypoints", k) for j, t in enumerate(targets) for k in range(len(t.get("waypoints") or []))]
        if targets and draw(st.booleans()):
            j = draw(st.integers(0, len(targets) - 1))
            targets[j]["north"], targets[j]["east"] = cn, ce
            return doc, _at(("targets", j, "north/east"), "is on land"), True
        parts = draw(st.sampled_from(places))
        _set(doc, parts, [cn, ce])
        return doc, _at(parts, "is on land"), True
    j = draw(st.integers(0, len(targets) - 1))
    t = targets[j]
    if what == "target":
        problem = draw(st.sampled_from(["two speeds", "no speed", "waypoints", "duplicate"]))
        if problem == "two speeds":
            t["speed_mps"], t["speed_kn"] = 1.0, 1.0
            return doc, _at(("targets", j, "speed_mps"), "exactly one"), True
        if problem == "no speed":
            t.pop("speed_mps", None), t.pop("speed_kn", None)
            return doc, _at(("targets", j, "speed_mps"), "exactly one"), True
        if problem == "waypoints":
            if t.get("behaviour", "constant") == "waypoints":
                t["waypoints"] = None
                return doc, _at(("targets", j, "waypoints"), "required"), True
            t["behaviour"] = draw(st.sampled_from(["constant", "erratic"]))
            t.pop("behaviour_params", None)
            t["waypoints"] = [list(doc["own_ship"]["goal"])]
            return doc, _at(("targets", j, "waypoints"), "only allowed"), True
        if len(targets) < 2:
            t["name"] = 5
            return doc, _at(("targets", j, "name")), True
        i, k = sorted(draw(st.lists(st.integers(0, len(targets) - 1), min_size=2, max_size=2, unique=True)))
        targets[k]["name"] = targets[i]["name"]
        return doc, _at(("targets", k, "name"), "duplicate name"), True
    if what == "contact":
        t["north"], t["east"] = doc["own_ship"]["start"]
        # The first pair in contact is reported, as 'targets[b].north/east: starts in contact with <a>'.
        return doc, (r"targets\[\d+\]\.north/east: starts in contact with ", (f"targets[{j}]",)), True
    # params: a value out of its range, an unknown name, a non-string name, a speed above U_max
    behaviour = t.get("behaviour", "constant")
    params = t.setdefault("behaviour_params", {})
    bad_values = {"turn_deg": [0, 90.5, -5], "mean_interval": [0, -1.0], "lookahead": [0.0], "clear_range": [-1],
                  "course_change_deg": [0, 181], "accel": [0], "turn_rate": [-1e-3]}
    usable = [k for k in bad_values if k in PARAMS[behaviour]]
    problem = draw(st.sampled_from(["unknown", "speed", "non-string", *(["range"] if usable else [])]))
    if problem == "range":
        key = draw(st.sampled_from(usable))
        stem = key.removesuffix("_deg")
        params.pop(stem, None), params.pop(f"{stem}_deg", None)  # else the error is "given twice"
        params[key] = draw(st.sampled_from(bad_values[key]))
        return doc, _at(("targets", j, "behaviour_params"), key, "must be in"), True
    if problem == "unknown":
        key = "zz" + draw(st.text(max_size=6))
        params[key] = 1.0
        return doc, _at(("targets", j, "behaviour_params"), "unknown key", repr(key)), True
    if problem == "non-string":
        params[draw(st.sampled_from([1, None, 2.5]))] = 1.0  # JSON turns the key into a string: then unknown
        return doc, _at(("targets", j, "behaviour_params")), True
    params["speed"] = U_MAX[t.get("vessel_class", "viknes830")] + draw(st.floats(1e-6, 1e6))
    return doc, _at(("targets", j, "behaviour_params", "speed"), "top speed"), True


def _check(message: str | None, expect: Expect) -> None:
    pattern, contains = expect
    assert message is not None, "the broken document was accepted"
    assert re.match(pattern, message), f"{message!r} does not start with {pattern!r}"
    assert all(c in message for c in contains), f"{message!r} lacks {contains}"


@props(150)
@given(data=st.data(), raw=documents())
def test_one_broken_field_is_refused_naming_it(workdir, data, raw):
    doc, expect, to_files = data.draw(broken(raw))
    _check(_refusal(lambda: ScenarioSpec.from_dict(doc)), expect)
    if not to_files:
        return
    # The same error from YAML and JSON files (JSON turns non-string keys into strings, so only the prefix).
    (workdir / "broken.yaml").write_text(yaml.safe_dump(doc), encoding="utf-8")
    (workdir / "broken.json").write_text(json.dumps(doc), encoding="utf-8")
    for name in ("broken.yaml", "broken.json"):
        _check(_refusal(lambda n=name: ScenarioSpec.load(workdir / n)), expect)


def test_regressions_found_by_the_properties():
    base = {"name": "t", "own_ship": {"start": [1000, 5000], "heading_deg": 0, "speed_mps": 5, "goal": [9000, 5000]}}

    def message(**edits: Any) -> str | None:
        doc = copy.deepcopy(base)
        for key, value in edits.items():
            parts = tuple(int(p) if p.isdigit() else p for p in key.split("__"))
            _set(doc, parts, value)
        return _refusal(lambda: ScenarioSpec.from_dict(doc))

    # A subnormal resolution overflowed math.ceil (OverflowError escaped).
    assert message(resolution=5e-324).startswith("resolution: 4.94066e-324 m gives more than 16000000 grid cells")
    # A 400-digit vortex coordinate overflowed Vortex's isfinite check (OverflowError escaped).
    vortex = {"north": 10**400, "east": 0, "circulation": 1.0, "core_radius": 1.0}
    assert message(current={"vortices": [vortex]}).startswith(
        "current.vortices[0].north: must be a finite number, got an integer of 401 digits")
    # An int too long for str() gave Python's own message, without the field ("Exceeds the limit (4300 digits)").
    assert message(resolution=10**5000).startswith("resolution: must be a finite number, got an integer of about")
    assert message(own_ship__start=[10**5000, 1]).startswith("own_ship.start[0]: must be a finite number")
    assert message(name=[10**5000]).startswith("name: must be a non-empty string, got <list>")
    # The top-speed error named 'own_ship.speed', a key the file does not have.
    assert message(own_ship__speed_mps=11).startswith("own_ship.speed_mps: 11 m/s is above the viknes830 top speed")
    del base["own_ship"]["speed_mps"]
    assert message(own_ship__speed_kn=25).startswith("own_ship.speed_kn: 25 kn (12.8611 m/s) is above the viknes830")
    base["own_ship"]["speed_mps"] = 5
    # A commanded speed above U_max in behaviour_params was accepted (and silently saturated by the dynamics).
    target = {"name": "a", "north": 3000, "east": 3000, "course_deg": 0, "speed_mps": 1,
              "behaviour_params": {"speed": 1e6}}
    assert message(targets=[target]).startswith("targets[0].behaviour_params.speed: 1e+06 m/s is above")
    # Angles lost a bit on save: radians(degrees(h)) != h for ~4 % of headings, and one ulp below π read back as -π.
    for heading_deg in (-2337.0474803576453, 100.00000000000001, 179.99999999999997, 359.99999999999994):
        doc = copy.deepcopy(base)
        doc["own_ship"]["heading_deg"] = heading_deg
        spec = ScenarioSpec.from_dict(doc)
        assert ScenarioSpec.from_dict(spec.to_dict()).own_ship.heading == spec.own_ship.heading, heading_deg
    spec = generate("crossing", np.random.default_rng(1))
    assert ScenarioSpec.from_dict(spec.to_dict()) == spec  # 20 of 60 crossing files changed on reload


# ----------------------------------------------------------------------------- random text
YAMLISH = st.text(alphabet=st.sampled_from(list("{}[]:,-?&*!|>'\"#%@`~\n\t .0123456789eE+_abxyzNn")), max_size=120)
JSONISH = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4),
    max_leaves=20,
)


def _check_load(path) -> None:
    """load(path) gives a spec or a ValueError: naming the file when it does not parse, else the one that
    from_dict gives for the parsed contents."""
    message = _refusal(lambda: ScenarioSpec.load(path))
    if message is None or message.startswith(f"{path}: "):
        return
    text = path.read_text(encoding="utf-8")  # as load reads it (universal newlines)
    parsed = json.loads(text) if path.suffix == ".json" else yaml.safe_load(text)
    assert message == _refusal(lambda: ScenarioSpec.from_dict(parsed))


@props(150)
@given(text=st.one_of(st.text(max_size=200), YAMLISH, JSONISH.map(json.dumps),
                      JSONISH.map(lambda v: yaml.safe_dump(v))),
       suffix=st.sampled_from([".yaml", ".yml", ".json"]))
def test_random_text_loads_or_raises_value_error(workdir, text, suffix):
    path = workdir / f"random{suffix}"
    path.write_text(text, encoding="utf-8")
    _check_load(path)


@props(60)
@given(blob=st.binary(max_size=300), suffix=st.sampled_from([".yaml", ".json"]))
def test_random_bytes_load_or_raise_value_error(workdir, blob, suffix):
    path = workdir / f"random{suffix}"
    path.write_bytes(blob)
    try:
        blob.decode("utf-8")
    except UnicodeDecodeError:
        assert _refusal(lambda: ScenarioSpec.load(path)).startswith(f"{path}: not a UTF-8 text file")
        return
    _check_load(path)


@props(40)
@given(raw=documents(), data=st.data(), suffix=st.sampled_from([".yaml", ".json"]))
def test_valid_files_with_random_edits_load_or_raise_value_error(workdir, raw, data, suffix):
    doc, _ = _split(raw)
    text = json.dumps(doc, indent=1) if suffix == ".json" else yaml.safe_dump(doc)
    for _ in range(data.draw(st.integers(1, 3))):
        i = data.draw(st.integers(0, len(text)))
        j = data.draw(st.integers(i, min(len(text), i + 8)))
        text = text[:i] + data.draw(st.sampled_from(["", "-", "9" * 30, "1e999", ".nan", "[", "}", ": ", "\n  ", "x",
                                                     "&a ", "*a", "!!binary ", "~", "true", "0x1F"])) + text[j:]
    path = workdir / f"edited{suffix}"
    path.write_text(text, encoding="utf-8")
    _check_load(path)


@props(150)
@given(value=JSONISH)
def test_any_plain_value_builds_a_spec_or_raises_value_error(value):
    _refusal(lambda: ScenarioSpec.from_dict(value))
    if isinstance(value, dict):
        _refusal(lambda: ScenarioSpec.from_dict({**value, "name": "x", "own_ship": value}))

