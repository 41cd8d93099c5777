"""Property-based tests of the core, with hypothesis.

* the map parsers raise nothing but their typed MapError subclasses, whatever the YAML (random
  documents and text), the image bytes (mutated PNG / PGM) or the S-57 cell (truncated and
  corrupted copies of the NOAA cell);
* a planner result reported as a success always satisfies the model bounds, the clearance and
  the goal region - checked by test/planning/planning_checks.py, independent of the planner;
* the plant's state stays finite under any bounded thrust sequence, faults and periods;
* the RBF network (weights, covariance, predictions, residual) stays finite under any bounded
  input stream, with either training rule;
* the controller's command is finite and within the thruster bounds for any finite state (zero
  thrust outside its plausibility envelope).

Every test runs a bounded number of examples with `derandomize=True`: CI explores the same
examples every run (the seed derives from the test's name), so a failure is reproducible.
"""
from __future__ import annotations

import io
import math
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, assume, event, given, settings
from hypothesis import strategies as st

from conftest import ENC_CELL
from usv_core.maps.enc import EncOptions, load_enc
from usv_core.maps.errors import MapError
from usv_core.maps.nav2_yaml import load_nav2_map
from usv_core.maps.occupancy import OccupancyMap
from usv_core.maps.scenario import load_scenario
from usv_core.maps.url import load_map_url

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "planning"))
from planning_checks import check_clearance, check_dynamics, check_goal  # noqa: E402


def bounded(max_examples: int):
    return settings(max_examples=max_examples, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


def only_map_errors(load, path):
    """`load(path)` either returns or raises a MapError; anything else fails the property."""
    try:
        load(path)
        event("loaded")
    except MapError as exc:
        event(type(exc).__name__)


# --- map parsers -----------------------------------------------------------------------------------------
NAV2_KEYS = ["image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh", "mode"]
SCENARIO_KEYS = ["chart", "window", "resolution", "safety_depth", "start", "goal", "goal_radius", "name",
                 "origin_lat", "origin_lon", "width", "height", "x", "y", "lat", "lon", "yaw"]
scalars = st.one_of(
    st.none(), st.booleans(), st.integers(),
    st.sampled_from([10 ** 400, -10 ** 400, 10 ** 309, 2 ** 63, -1, 0]),   # YAML integers are unbounded
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=20),
    st.sampled_from(["m.pgm", "a.png", "US5AK5SI.000", str(ENC_CELL), "trinary", "raw", "scale", "", "..", "/"]))
documents = st.recursive(
    scalars,
    lambda inner: st.one_of(st.lists(inner, max_size=5),
                            st.dictionaries(st.sampled_from(NAV2_KEYS + SCENARIO_KEYS) | st.text(max_size=8),
                                            inner, max_size=8)),
    max_leaves=30)


def _pgm_bytes() -> bytes:
    from PIL import Image
    buf = io.BytesIO()
    Image.fromarray(np.full((12, 16), 254, dtype=np.uint8)).save(buf, format="PPM")
    return buf.getvalue()


NAV2_TEMPLATE = {"image": "m.pgm", "resolution": 0.5, "origin": [0.0, 0.0, 0.0], "negate": 0,
                 "occupied_thresh": 0.65, "free_thresh": 0.196, "mode": "trinary"}
SCENARIO_TEMPLATE = {"name": "fuzz", "chart": str(ENC_CELL), "resolution": 25.0, "safety_depth": 1.0,
                     "window": {"origin_lat": 59.59, "origin_lon": -151.43, "width": 1500.0, "height": 1200.0},
                     "start": {"x": 100.0, "y": 100.0, "lat": 59.5909, "lon": -151.4282, "yaw": 0.0},
                     "goal": {"x": 1200.0, "y": 1000.0, "lat": 59.5990, "lon": -151.4089}, "goal_radius": 10.0}


#: Values a hand-edited YAML may hold where a number, a string or a mapping is expected.
HOSTILE = [10 ** 400, -10 ** 400, math.nan, math.inf, -math.inf, 1e300, -1e300, 0, -1, 0.0, "", "x", None, True,
           [], {}, [1, 2, 3], [math.nan, 0, 0], [10 ** 400, 0, 0]]


@st.composite
def near_valid_documents(draw):
    """A valid Nav2 map or scenario YAML with a few keys (also nested ones) replaced or removed."""
    doc = yaml.safe_load(yaml.safe_dump(draw(st.sampled_from([NAV2_TEMPLATE, SCENARIO_TEMPLATE]))))
    for _ in range(draw(st.integers(1, 4))):
        target = doc
        keys = list(target)
        key = draw(st.sampled_from(keys))
        if isinstance(target[key], dict) and draw(st.booleans()):
            target, key = target[key], draw(st.sampled_from(list(target[key])))
        if draw(st.integers(0, 5)) == 0:
            del target[key]
        else:
            target[key] = draw(st.sampled_from(HOSTILE) | documents)
    return doc


@bounded(200)
@given(doc=documents | near_valid_documents() | near_valid_documents())
def test_map_yaml_documents_raise_only_map_errors(doc):
    with tempfile.TemporaryDirectory() as d:
        (Path(d) / "m.pgm").write_bytes(_pgm_bytes())
        path = Path(d) / "map.yaml"
        try:
            text = yaml.safe_dump(doc)
        except (yaml.YAMLError, OverflowError, ValueError):
            assume(False)
        path.write_text(text)
        for load in (load_nav2_map, load_scenario, lambda p: load_map_url(str(p))):
            only_map_errors(load, path)


deep_nesting = st.tuples(st.sampled_from("[{"), st.sampled_from([1100, 6000])).map(
    lambda t: t[0] * t[1] + {"[": "]", "{": "}"}[t[0]] * t[1])   # deeper than the parser's stack


@bounded(100)
@given(text=st.text(max_size=300) | st.binary(max_size=300).map(lambda b: b.decode("latin-1"))
       | st.text(max_size=300) | st.binary(max_size=300).map(lambda b: b.decode("latin-1")) | deep_nesting)
def test_map_yaml_text_raises_only_map_errors(text):
    # every loader reads YAML through maps.yaml_keys.read_yaml_mapping; a deep document (slow
    # to refuse: ~0.5 s) goes through one of them only
    loaders = (load_nav2_map, load_scenario, lambda p: load_map_url(str(p)))
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "map.yaml"
        path.write_bytes(text.encode("utf-8", "surrogatepass"))
        for load in loaders[:1] if len(text) > 2000 else loaders:
            only_map_errors(load, path)


IMAGE_FORMATS = ("PNG", "PPM", "BMP", "GIF", "TIFF")


def _image(fmt: str) -> bytes:
    from PIL import Image
    buf = io.BytesIO()
    rng = np.random.default_rng(0)
    Image.fromarray((rng.random((12, 16)) * 255).astype(np.uint8)).save(buf, format=fmt)
    return buf.getvalue()


SEED_IMAGES = {fmt: _image(fmt) for fmt in IMAGE_FORMATS}


@bounded(150)
@given(fmt=st.sampled_from(IMAGE_FORMATS), cut=st.floats(0.0, 1.0),
       flips=st.lists(st.tuples(st.floats(0.0, 1.0), st.integers(0, 255)), max_size=8),
       mode=st.sampled_from(["trinary", "scale", "raw"]))
def test_map_images_raise_only_map_errors(fmt, cut, flips, mode):
    data = bytearray(SEED_IMAGES[fmt])
    for where, value in flips:
        data[min(int(where * len(data)), len(data) - 1)] = value
    data = data[:max(0, int(round(cut * len(data))))] if cut < 1.0 else data
    with tempfile.TemporaryDirectory() as d:
        (Path(d) / "m.img").write_bytes(bytes(data))
        path = Path(d) / "map.yaml"
        path.write_text(f"image: m.img\nresolution: 0.5\norigin: [0, 0, 0]\nnegate: 0\n"
                        f"occupied_thresh: 0.65\nfree_thresh: 0.196\nmode: {mode}\n")
        only_map_errors(load_nav2_map, path)


CELL_BYTES = ENC_CELL.read_bytes()


@bounded(250)
@given(cut=st.just(1.0) | st.just(1.0) | st.floats(0.0, 1.0),     # mostly whole files: corrupt, not cut
       flips=st.lists(st.tuples(st.floats(0.0, 1.0), st.sampled_from([0, 0x41, 0xFF]) | st.integers(0, 255)),
                      min_size=1, max_size=30),
       splice=st.none() | st.none() | st.tuples(st.floats(0.0, 1.0), st.floats(0.0, 1.0)))
def test_truncated_or_corrupted_s57_cells_raise_only_map_errors(cut, flips, splice):
    data = bytearray(CELL_BYTES)
    for where, value in flips:
        data[min(int(where * len(data)), len(data) - 1)] = value
    if splice is not None:   # drop a stretch of records
        a, b = sorted(int(f * len(data)) for f in splice)
        data = data[:a] + data[b:]
    if cut < 1.0:
        data = data[:int(cut * len(data))]
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "FUZZ.000"
        path.write_bytes(bytes(data))
        only_map_errors(lambda p: load_enc(p, EncOptions(resolution=25.0)), path)


# --- planners ----------------------------------------------------------------------------------------------------
@st.composite
def planning_problems(draw):
    """A random map (up to four rectangular islands) with a start and a goal in free water."""
    resolution = draw(st.sampled_from([1.0, 2.0]))
    width, height = draw(st.integers(40, 90)), draw(st.integers(30, 70))
    size_x, size_y = width * resolution, height * resolution
    occ = np.zeros((height, width), dtype=bool)
    for _ in range(draw(st.integers(0, 4))):
        x0, y0 = draw(st.integers(0, width - 1)), draw(st.integers(0, height - 1))
        occ[y0:y0 + draw(st.integers(1, 25)), x0:x0 + draw(st.integers(1, 25))] = True
    margin = 6.0   # m: the hull clearance (radius + safety margin, 3 m) plus 1.5 cells, from the border
    point = st.tuples(st.floats(margin, size_x - margin), st.floats(margin, size_y - margin))
    start, goal = draw(point), draw(point)
    cx, cy = np.meshgrid((np.arange(width) + 0.5) * resolution, (np.arange(height) + 0.5) * resolution)
    for px, py in (start, goal):   # free water around both ends
        occ[np.hypot(cx - px, cy - py) < margin + resolution] = False
    return dict(map=OccupancyMap(occ, resolution), start=start, goal=goal,
                yaw=draw(st.floats(-math.pi, math.pi)), speed=draw(st.floats(0.0, 1.0)),
                radius=draw(st.floats(2.0, 12.0)), planner=draw(st.sampled_from(
                    ["kino_rrt_star_smart", "kino_rrt_star", "rrt_star_smart", "rrt_star"])),
                seed=draw(st.integers(0, 2 ** 32 - 1)), iterations=draw(st.integers(100, 500)))


@bounded(60)
@given(p=planning_problems())
def test_a_planner_success_satisfies_bounds_clearance_and_goal(p):
    from usv_core.planning import (PlannerStatus, PlanningContext, ProblemDefinition, Termination,
                                   make_planner)
    occ_map = p["map"]
    ctx = PlanningContext(occ_map)
    problem = ProblemDefinition.create(p["start"], p["yaw"], p["speed"], p["goal"], p["radius"], ctx.limits)
    result = make_planner(p["planner"], ctx, problem, seed=p["seed"]).solve(Termination(p["iterations"], 20.0))
    assert isinstance(result.status, PlannerStatus)
    event(f"{p['planner']}: {result.status.name}")
    if result.status is not PlannerStatus.EXACT_SOLUTION:
        return
    traj = result.trajectory
    check_clearance(traj, occ_map, ctx.validity.required_clearance)
    if traj.kinodynamic:
        check_dynamics(traj, problem.start_state, ctx.limits)
        check_goal(traj, problem.goal, stop=True)
    else:
        end = traj.knot_states[-1]
        assert math.hypot(end[0] - problem.goal.x, end[1] - problem.goal.y) <= problem.goal.radius + 1e-9
    assert math.isfinite(result.path_length) and math.isfinite(result.path_cost)


# --- plant --------------------------------------------------------------------------------------------------------
finite_thrust = st.floats(allow_nan=False, allow_infinity=False)   # any finite number: saturation bounds it
faults = st.lists(st.tuples(st.sampled_from([0, 1]), st.sampled_from([0, 1, 2]), st.floats(0.0, 1.0),
                            st.floats(0.5, 99.5)), max_size=2)


@bounded(80)
@given(initial=st.tuples(st.floats(-1e4, 1e4), st.floats(-1e4, 1e4), st.floats(-10, 10), st.floats(-3, 3),
                         st.floats(-3, 3), st.floats(-2, 2)),
       commands=st.lists(st.tuples(finite_thrust, finite_thrust), min_size=1, max_size=60),
       period=st.floats(0.01, 0.5), fault=faults, disturbance=st.booleans())
def test_the_plant_state_stays_finite_under_any_bounded_thrust(initial, commands, period, fault, disturbance):
    from usv_core.faults import FaultError, fault_state_of
    from usv_core.plant import PlantSimulator
    from usv_core.vessel import load_vessel_config
    vessel = load_vessel_config()
    plant = PlantSimulator(vessel, initial, disturbance_enabled=disturbance)
    listed = [thruster for thruster, *_ in fault]
    if len(set(listed)) < len(listed):          # the only invalid draw: one thruster twice
        with pytest.raises(FaultError, match="listed twice"):
            fault_state_of(fault, vessel.thrusters)
    else:                                        # every other draw is a valid fault: applied
        plant.set_faults(fault_state_of(fault, vessel.thrusters))
    for cmd in commands:
        result = plant.step(cmd, period)
        assert np.all(np.isfinite(result.state)) and np.all(np.isfinite(result.delivered))
        lo, hi = plant.faults.bounds(vessel.thrusters)
        assert np.all(result.delivered >= lo - 1e-9) and np.all(result.delivered <= hi + 1e-9)


# --- RBF network ----------------------------------------------------------------------------------------------
@bounded(80)
@given(rule=st.sampled_from(["rls", "gradient"]), forgetting=st.floats(0.5, 1.0),
       rate=st.floats(1e-3, 1.9), centres=st.integers(1, 40), seed=st.integers(0, 1000),
       stream=st.lists(st.tuples(st.lists(st.floats(-1e3, 1e3), min_size=5, max_size=5),
                                 st.lists(st.floats(-1e3, 1e3), min_size=3, max_size=3),
                                 st.floats(1e-3, 1.0)), min_size=1, max_size=150))
def test_the_rbf_network_stays_finite_under_any_bounded_stream(rule, forgetting, rate, centres, seed, stream):
    from usv_core.control.rbf import RBFConfig, RBFNetwork
    net = RBFNetwork(RBFConfig(num_centres=centres, rule=rule, forgetting=forgetting, learning_rate=rate,
                               seed=seed))
    for q, y, dt in stream:
        err = net.train(q, y, dt)
        assert np.all(np.isfinite(err))
    assert np.all(np.isfinite(net.W)) and np.all(np.isfinite(net.P))
    assert math.isfinite(net.residual())
    probe = np.array([q for q, _, _ in stream[-5:]])
    assert np.all(np.isfinite(net.predict(probe)))


# --- controller ------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def controllers():
    from usv_core.control.controller import ControllerConfig, TrackingController
    from usv_core.control.reference import StraightLine
    from usv_core.vessel import load_vessel_config
    out = {}
    for mode in ("traditional", "rbf_ftc"):
        c = TrackingController(load_vessel_config(), ControllerConfig(mode=mode))
        c.set_path(StraightLine((0.0, 0.0), 0.0))
        out[mode] = c
    return out


#: The plausibility envelope the controller documents (usv_core.control.controller.STATE_LIMITS),
#: restated: |X|, |Y| <= 1e7 m, any yaw, |u|, |v| <= 20 m/s, |r| <= 10 rad/s.
PLAUSIBLE_STATE = (1e7, 1e7, math.inf, 20.0, 20.0, 10.0)


INSIDE = st.tuples(st.floats(-1e7, 1e7), st.floats(-1e7, 1e7), st.floats(-100, 100),
                   st.floats(-20, 20), st.floats(-20, 20), st.floats(-10, 10))


@st.composite
def just_outside(draw):
    """A state inside the envelope but for one coordinate, up to 3 times beyond its limit."""
    state = list(draw(INSIDE))
    i = draw(st.sampled_from([0, 1, 3, 4, 5]))
    state[i] = draw(st.sampled_from([-1.0, 1.0])) * PLAUSIBLE_STATE[i] * draw(st.floats(1.000001, 3.0))
    return tuple(state)


@bounded(60)
@given(mode=st.sampled_from(["traditional", "rbf_ftc"]),
       states=st.lists(st.tuples(*[st.floats(allow_nan=False, allow_infinity=False)] * 6) | INSIDE | just_outside(),
                       min_size=1, max_size=4))
def test_the_controller_command_is_finite_and_within_the_bounds(controllers, mode, states):
    ctrl = controllers[mode]
    lo, hi = ctrl.vessel.thrusters.min_thrust, ctrl.vessel.thrusters.max_thrust
    for k, state in enumerate(states):
        out = ctrl.compute(1000.0 + 0.1 * k, state)
        assert np.all(np.isfinite(out.thrust)), (state, out.message)
        assert np.all(out.thrust >= lo - 1e-9) and np.all(out.thrust <= hi + 1e-9), (state, out.thrust)
        if any(abs(v) > limit for v, limit in zip(state, PLAUSIBLE_STATE)):
            assert np.all(out.thrust == 0.0) and not out.ok, (state, out.thrust)
            assert "implausible state" in out.message, out.message
