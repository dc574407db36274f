"""The fast path for plain collision objects gives exactly the full parse's answer, or none.

``_plain_object`` skips the full parse's field naming for the common object (an ``add`` of
primitives at plain poses); whatever it accepts must parse to the same object the full path
builds, and whatever the full path refuses it must leave to the full path.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from plansidecar.protocol import ProtocolError
from plansidecar.protocol import world as W
from plansidecar.protocol.limits import MAX_DIMENSION_M, MAX_SHAPES_PER_OBJECT

DIMENSIONS = {"box": 3, "sphere": 1, "cylinder": 2, "cone": 2, "capsule": 2}
good_size = st.one_of(st.floats(min_value=1e-6, max_value=MAX_DIMENSION_M), st.integers(min_value=1, max_value=3))
bad_sizes = [0.0, -0.1, math.nan, math.inf, MAX_DIMENSION_M * 1.01, True, 10**400, "1", 0, -2]
unit = st.floats(min_value=-1.0, max_value=1.0)
plain_pose = st.fixed_dictionaries({
    "position": st.lists(st.floats(min_value=-3.0, max_value=3.0), min_size=3, max_size=3),
    "orientation": st.lists(unit, min_size=4, max_size=4).filter(lambda q: math.hypot(*q) > 1e-3),
})
primitive = st.sampled_from(sorted(DIMENSIONS)).flatmap(lambda kind: st.fixed_dictionaries(
    {"type": st.just(kind), "dimensions": st.lists(good_size, min_size=DIMENSIONS[kind], max_size=DIMENSIONS[kind])}))


@st.composite
def plain_objects(draw: st.DrawFn) -> dict:
    prims = draw(st.lists(primitive, min_size=1, max_size=3))
    value = {"id": draw(st.sampled_from(["Can1", "table/top", "shelf_2", "9lives", "a" * 128])), "primitives": prims}
    layout = draw(st.sampled_from(["poses", "none", "empty", "absent"]))
    if layout == "poses":
        value["primitive_poses"] = draw(st.lists(plain_pose, min_size=len(prims), max_size=len(prims)))
    elif layout != "absent":
        value["primitive_poses"] = None if layout == "none" else []
    if draw(st.booleans()):
        value["operation"] = "add"
    return value


def _set(key: str, new: object) -> Callable[[dict], None]:
    return lambda v: v.__setitem__(key, new)


def _first_primitive(key: str, new: object) -> Callable[[dict], None]:
    return lambda v: v["primitives"][0].__setitem__(key, new)


def _first_size(new: object) -> Callable[[dict], None]:
    return lambda v: v["primitives"][0]["dimensions"].__setitem__(0, new)


MUTATIONS: list[Callable[[dict], None]] = [
    *(_set("operation", op) for op in ("ADD", "move", "remove", "append", 0, 2, None)),
    _set("header", {"frame_id": "panda_link0"}), _set("header", {}), _set("pose", {"position": [0.1, 0, 0]}),
    _set("meshes", []), _set("mesh_poses", []),
    _set("meshes", [{"vertices": [[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0]], "triangles": [[0, 1, 2]]}]),
    lambda v: v.__setitem__("primitive_poses", [{"position": [0.1, 0.0, 0.0], "orientation": [0, 0, 0, 1]}]
                            * (len(v["primitives"]) + 1)), *(_set("id", i) for i in ("", "-bad", "a" * 129, None, 7)),
    _set("primitive_poses", [{"position": {"x": 0.1, "y": 0.0, "z": 0.0}}] * MAX_SHAPES_PER_OBJECT),
    _set("primitive_poses", [[0, 0, 0]]), _set("primitive_poses", ({},)), _set("primitives", []),
    _set("primitives", None), lambda v: v.__setitem__("primitives", v["primitives"] * (MAX_SHAPES_PER_OBJECT + 1)),
    *(_first_primitive("type", t) for t in ("Box", "CYLINDER", "torus", "", 1, 3, None)),
    _first_primitive("dimensions", None), _first_primitive("dimensions", [0.1] * 4),
    lambda v: v["primitives"][0]["dimensions"].pop(),
    *(_first_size(s) for s in bad_sizes),
]


def _full_parse(value: object, monkeypatch: pytest.MonkeyPatch) -> W.CollisionObject | ProtocolError:
    with monkeypatch.context() as m:
        m.setattr(W, "_plain_object", lambda _value: None)
        try:
            return W.parse_collision_object(value, "collision object")
        except ProtocolError as exc:
            return exc


SETTINGS = settings(max_examples=25, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


@pytest.mark.parametrize("mutate", MUTATIONS)
@SETTINGS
@given(value=plain_objects())
def test_the_fast_path_takes_plain_objects_and_agrees_on_one_field_changed(
        monkeypatch: pytest.MonkeyPatch, value: dict, mutate: Callable[[dict], None]) -> None:
    fast = W._plain_object(value)
    assert fast is not None and fast == _full_parse(value, monkeypatch)
    changed = copy.deepcopy(value)
    mutate(changed)
    full = _full_parse(changed, monkeypatch)
    fast = W._plain_object(changed)
    if isinstance(full, ProtocolError):
        assert fast is None
    elif fast is not None:
        assert fast == full

