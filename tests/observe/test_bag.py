"""observe_bag: ROS 1 and ROS 2 bags written from a simulated corridor give the live observer values."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_typestore
from scipy import ndimage

from ctxnav.nav.costmap import INSCRIBED, LETHAL, Costmap2D
from ctxnav.nav.costmap_publisher import PublishedCostmap
from ctxnav.nav.planner import GlobalPlan
from ctxnav.observe import BagError, ObserverSuite, observe_bag
from ctxnav.sim.lidar import Scan
from ctxnav.sim.robot import RobotState, Twist
from ctxnav.sim.simulator import Simulator
from ctxnav.world.corridor import write_corridor
from ctxnav.world.geometry import Pose
from ctxnav.world.scenario import load_scenario, rasterize_obstacles

BASE_NS = 1_700_000_000_000_000_000
STEP_NS = 50_000_000
STEPS = 50
COSTMAP = "/move_base/local_costmap/costmap"
TOPICS = {"/scan": "sensor_msgs/msg/LaserScan", "/odom": "nav_msgs/msg/Odometry",
          "/move_base/local_costmap/costmap": "nav_msgs/msg/OccupancyGrid",
          "/move_base/NavfnROS/plan": "nav_msgs/msg/Path"}


@dataclass
class Step:
    """What the robot logged at one control step (costmap and plan only when they were published)."""

    k: int
    t: float
    state: RobotState
    scan: Scan
    costmap: Costmap2D | None
    plan: GlobalPlan | None


def local_costmap(mask: np.ndarray, grid, x: float, y: float) -> Costmap2D:
    """Rasterise a 5 x 5 m rolling window of the occupancy mask around (x, y) with a 0.2 m inflation."""
    res = grid.resolution
    c0 = int(math.floor((x - grid.origin[0]) / res)) - 50
    r0 = int(math.floor((y - grid.origin[1]) / res)) - 50
    window = mask[r0:r0 + 100, c0:c0 + 100]
    dist = ndimage.distance_transform_edt(~window) * res
    costs = np.zeros(window.shape, np.uint8)
    costs[dist <= 0.2] = 128
    costs[dist <= 0.1] = INSCRIBED
    costs[window] = LETHAL
    return Costmap2D(costs, res, grid.origin[0] + c0 * res, grid.origin[1] + r0 * res)


def straight_plan(x0: float, y0: float, x1: float = 26.0) -> GlobalPlan:
    n = int((x1 - x0) / 0.05) + 1
    xs = np.linspace(x0, x1, n)
    ys = np.linspace(y0, 0.0, n)
    return GlobalPlan(np.column_stack([xs, ys, np.zeros(n)]))


@pytest.fixture(scope="module")
def scene(tmp_path_factory: pytest.TempPathFactory) -> list[Step]:
    """Simulate 2.5 s in a cluttered corridor; costmap at 10 Hz from step 2, plan at t = 0 and 1 s."""
    scenario = load_scenario(write_corridor(tmp_path_factory.mktemp("corridor"), 3.0, 4.0))
    sim = Simulator(scenario)
    # start inside the corridor, 0.6 m from the left shelves, so the clearance matters at 0.6 m/s
    obs, info = sim.reset(seed=3, options={"start": Pose(3.0, 0.9, 0.0)})
    assert not obs.contact
    mask = rasterize_obstacles(scenario.grid_map, info["obstacles"])
    steps = []
    for k in range(STEPS):
        p = obs.state.pose
        # float32 ranges: what a LaserScan message can hold
        ranges = obs.scan.ranges.astype(np.float32).astype(np.float64)
        if k % 7 == 3:
            ranges[k] = np.nan
        scan = Scan(ranges, float(np.float32(obs.scan.angle_min_rad)),
                    float(np.float32(obs.scan.angle_increment_rad)), float(np.float32(obs.scan.range_min_m)),
                    float(np.float32(obs.scan.range_max_m)))
        costmap = local_costmap(mask, scenario.grid_map, p.x, p.y) if k >= 2 and k % 2 == 0 else None
        plan = straight_plan(p.x, p.y) if k in (0, 20) else None
        steps.append(Step(k, k * STEP_NS * 1e-9, obs.state, scan, costmap, plan))
        obs, *_ = sim.step(Twist(0.6, -0.1 if k < 25 else 0.1))
    return steps


def live_rows(steps: list[Step]) -> pd.DataFrame:
    """Return what ObserverSuite gives live, with the latest costmap and plan, for scans that have both.

    Each costmap message is one publication (its densities held until the next), as a subscriber sees it.
    """
    suite = ObserverSuite()
    costmap = plan = None
    rows = []
    for s in steps:
        if s.costmap is not None:
            grid = to_occupancy_grid(s.costmap)
            costmap = PublishedCostmap(grid.costs, grid.resolution, grid.origin_x, grid.origin_y, s.t)
        plan = s.plan or plan
        if costmap is None or plan is None:
            continue
        m = suite.observe(s.t, s.state, s.scan, plan, costmap)
        rows.append({"t": s.t, "x": s.state.pose.x, "y": s.state.pose.y, "yaw": s.state.pose.yaw,
                     "v": s.state.v, "w": s.state.w, **m})
    return pd.DataFrame(rows)


def to_occupancy_grid(costmap: Costmap2D) -> Costmap2D:
    """Translate costmap_2d costs to OccupancyGrid values like costmap_2d_publisher (254->100, 253->99)."""
    c = costmap.costs.astype(np.int16)
    data = np.where(c == 255, -1, np.where(c == 254, 100, np.where(c == 253, 99, (c * 97) // 251 + (c > 0))))
    return Costmap2D(data.astype(np.int8), costmap.resolution, costmap.origin_x, costmap.origin_y)


class Messages:
    """Build the four message types in one typestore (ROS 1 headers carry ``seq``)."""

    def __init__(self, store: Stores) -> None:
        self.ts = get_typestore(store)
        self.ros1 = store == Stores.ROS1_NOETIC
        self.T = self.ts.types

    def header(self, stamp_ns: int, frame: str):
        stamp = self.T["builtin_interfaces/msg/Time"](sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9)
        if self.ros1:
            return self.T["std_msgs/msg/Header"](seq=0, stamp=stamp, frame_id=frame)
        return self.T["std_msgs/msg/Header"](stamp=stamp, frame_id=frame)

    def pose(self, x: float, y: float, yaw: float):
        P = self.T
        return P["geometry_msgs/msg/Pose"](
            position=P["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
            orientation=P["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(yaw / 2),
                                                          w=math.cos(yaw / 2)))

    def scan(self, s: Scan, stamp_ns: int):
        n = s.ranges.size
        return self.T["sensor_msgs/msg/LaserScan"](
            header=self.header(stamp_ns, "base_laser"), angle_min=s.angle_min_rad,
            angle_max=s.angle_min_rad + (n - 1) * s.angle_increment_rad,
            angle_increment=s.angle_increment_rad,
            time_increment=0.0, scan_time=0.1, range_min=s.range_min_m, range_max=s.range_max_m,
            ranges=s.ranges.astype(np.float32), intensities=np.zeros(0, np.float32))

    def odom(self, st: RobotState, stamp_ns: int):
        P = self.T
        v3 = P["geometry_msgs/msg/Vector3"]
        return P["nav_msgs/msg/Odometry"](
            header=self.header(stamp_ns, "odom"), child_frame_id="base_link",
            pose=P["geometry_msgs/msg/PoseWithCovariance"](pose=self.pose(st.pose.x, st.pose.y, st.pose.yaw),
                                                           covariance=np.zeros(36)),
            twist=P["geometry_msgs/msg/TwistWithCovariance"](
                twist=P["geometry_msgs/msg/Twist"](linear=v3(x=st.v, y=0.0, z=0.0),
                                                   angular=v3(x=0.0, y=0.0, z=st.w)),
                covariance=np.zeros(36)))

    def grid(self, cm: Costmap2D, stamp_ns: int, yaw: float = 0.0):
        P = self.T
        og = to_occupancy_grid(cm)
        info = P["nav_msgs/msg/MapMetaData"](
            map_load_time=P["builtin_interfaces/msg/Time"](sec=0, nanosec=0), resolution=cm.resolution,
            width=cm.size_x, height=cm.size_y, origin=self.pose(cm.origin_x, cm.origin_y, yaw))
        return P["nav_msgs/msg/OccupancyGrid"](header=self.header(stamp_ns, "odom"), info=info,
                                               data=og.costs.ravel().astype(np.int8))

    def path(self, plan: GlobalPlan, stamp_ns: int):
        P = self.T
        poses = [P["geometry_msgs/msg/PoseStamped"](header=self.header(stamp_ns, "map"), pose=self.pose(*row))
                 for row in plan.poses]
        return P["nav_msgs/msg/Path"](header=self.header(stamp_ns, "map"), poses=poses)

    def serialize(self, msg, msgtype: str) -> bytes:
        if self.ros1:
            return self.ts.serialize_ros1(msg, msgtype)
        return self.ts.serialize_cdr(msg, msgtype)


def write_bag(path: Path, version: int, records: list[tuple[str, str, int, object]],
              msgs: Messages, topics: dict[str, str] | None = None) -> Path:
    """Write (topic, msgtype, stamp_ns, message) records; ``topics`` declares connections (default: used)."""
    topics = topics if topics is not None else {r[0]: r[1] for r in records}
    writer = Writer1(path) if version == 1 else Writer2(path, version=9)
    with writer:
        conns = {t: writer.add_connection(t, mt, typestore=msgs.ts) for t, mt in topics.items()}
        for topic, msgtype, stamp, msg in records:
            writer.write(conns[topic], stamp, msgs.serialize(msg, msgtype))
    return path


def scene_records(steps: list[Step], msgs: Messages) -> list[tuple[str, str, int, object]]:
    """Return the scene as bag records; the scan is written before the odometry of the same instant."""
    recs = []
    for s in steps:
        stamp = BASE_NS + s.k * STEP_NS
        recs.append(("/scan", TOPICS["/scan"], stamp, msgs.scan(s.scan, stamp)))
        recs.append(("/odom", TOPICS["/odom"], stamp, msgs.odom(s.state, stamp)))
        if s.costmap is not None:
            recs.append((COSTMAP, TOPICS[COSTMAP], stamp, msgs.grid(s.costmap, stamp)))
        if s.plan is not None:
            recs.append(("/move_base/NavfnROS/plan", TOPICS["/move_base/NavfnROS/plan"], stamp,
                         msgs.path(s.plan, stamp)))
    return recs


BAG_KINDS = [pytest.param(1, Stores.ROS1_NOETIC, "run.bag", id="ros1"),
             pytest.param(2, Stores.ROS2_HUMBLE, "run_bag", id="ros2")]


@pytest.mark.parametrize(("version", "store", "name"), BAG_KINDS)
def test_bag_gives_the_live_values(tmp_path: Path, scene: list[Step], version: int, store: Stores,
                                   name: str) -> None:
    msgs = Messages(store)
    bag = write_bag(tmp_path / name, version, scene_records(scene, msgs), msgs)
    out = tmp_path / "out" / "observed.parquet"
    df = observe_bag(bag, out)
    live = live_rows(scene)
    # rows start with the first costmap (step 2); scan and odometry share their timestamps
    assert len(df) == STEPS - 2
    assert list(df.columns[:6]) == ["t", "x", "y", "yaw", "v", "w"]
    assert list(df.columns[6:-1]) == list(ObserverSuite().columns)
    assert df.columns[-1] == "stamp_ns"
    assert df["stamp_ns"].iloc[0] == BASE_NS + 2 * STEP_NS
    for col in live.columns:
        np.testing.assert_allclose(df[col].to_numpy(), live[col].to_numpy(), rtol=0, atol=1e-9, err_msg=col)
    # the scene is not trivial: obstacles come close, the robot turns, the windows see shelves
    assert df["safety"].min() < 1.0
    assert df["od_4m"].max() > 0.0
    assert df["performance"].iloc[-1] > 0.2
    pd.testing.assert_frame_equal(pd.read_parquet(out), df)
    assert [p.name for p in out.parent.iterdir()] == ["observed.parquet"]


@pytest.mark.parametrize(("version", "store", "name"), BAG_KINDS)
def test_missing_topic_names_the_topic_and_lists_the_bag(tmp_path: Path, scene: list[Step], version: int,
                                                         store: Stores, name: str) -> None:
    msgs = Messages(store)
    recs = [r for r in scene_records(scene[:5], msgs) if r[0] != "/odom"]
    bag = write_bag(tmp_path / name, version, recs, msgs)
    with pytest.raises(BagError, match=r"topic /odom not in bag; it has: /move_base/NavfnROS/plan "
                                       r"\[nav_msgs/msg/Path\], .*/scan \[sensor_msgs/msg/LaserScan\]"):
        observe_bag(bag, tmp_path / "x.parquet")
    assert not (tmp_path / "x.parquet").exists()


def test_empty_bag(tmp_path: Path) -> None:
    msgs = Messages(Stores.ROS1_NOETIC)
    bag = write_bag(tmp_path / "empty.bag", 1, [], msgs, topics={})
    with pytest.raises(BagError, match=r"empty\.bag: bag is empty"):
        observe_bag(bag, tmp_path / "x.parquet")


def test_topic_without_messages(tmp_path: Path, scene: list[Step]) -> None:
    msgs = Messages(Stores.ROS2_HUMBLE)
    recs = [r for r in scene_records(scene[:5], msgs) if r[0] != "/odom"]
    bag = write_bag(tmp_path / "b", 2, recs, msgs, topics=TOPICS)
    with pytest.raises(BagError, match="topic /odom has no messages"):
        observe_bag(bag, tmp_path / "x.parquet")


def test_wrong_message_type(tmp_path: Path, scene: list[Step]) -> None:
    msgs = Messages(Stores.ROS1_NOETIC)
    recs = [r for r in scene_records(scene[:5], msgs) if r[0] != "/scan"]
    text = msgs.T["std_msgs/msg/String"](data="hello")
    recs.append(("/scan", "std_msgs/msg/String", BASE_NS, text))
    bag = write_bag(tmp_path / "w.bag", 1, recs, msgs)
    with pytest.raises(BagError, match="topic /scan has type std_msgs/msg/String, "
                                       "expected sensor_msgs/msg/LaserScan"):
        observe_bag(bag, tmp_path / "x.parquet")


def test_unreadable_bag(tmp_path: Path) -> None:
    bag = tmp_path / "garbage.bag"
    bag.write_bytes(b"this is not a rosbag at all\n" * 10)
    with pytest.raises(BagError, match=r"garbage\.bag: cannot read bag"):
        observe_bag(bag, tmp_path / "x.parquet")


def test_missing_and_unknown_paths(tmp_path: Path) -> None:
    with pytest.raises(BagError, match=r"nope\.bag: no such bag file or directory"):
        observe_bag(tmp_path / "nope.bag", tmp_path / "x.parquet")
    other = tmp_path / "notes.txt"
    other.write_text("x")
    with pytest.raises(BagError, match=r"notes\.txt: not a ROS 1 bag"):
        observe_bag(other, tmp_path / "x.parquet")
    empty_dir = tmp_path / "dir"
    empty_dir.mkdir()
    with pytest.raises(BagError, match=r"dir: cannot read bag"):
        observe_bag(empty_dir, tmp_path / "x.parquet")


def test_rotated_costmap_is_rejected(tmp_path: Path, scene: list[Step]) -> None:
    msgs = Messages(Stores.ROS2_HUMBLE)
    recs = []
    for topic, mt, stamp, msg in scene_records(scene[:6], msgs):
        if topic == COSTMAP:
            cm = next(s.costmap for s in scene if s.costmap is not None)
            msg = msgs.grid(cm, stamp, yaw=0.3)
        recs.append((topic, mt, stamp, msg))
    bag = write_bag(tmp_path / "rot", 2, recs, msgs)
    with pytest.raises(BagError, match=r"rot: /move_base/local_costmap/costmap at t=0\.100 s: "
                                       r"costmap origin yaw 0\.300000 rad is not supported"):
        observe_bag(bag, tmp_path / "x.parquet")


def test_no_scan_after_all_topics(tmp_path: Path, scene: list[Step]) -> None:
    msgs = Messages(Stores.ROS1_NOETIC)
    recs = [r for r in scene_records(scene[:5], msgs) if r[0] != "/move_base/NavfnROS/plan"]
    late = BASE_NS + 10 * STEP_NS
    recs.append(("/move_base/NavfnROS/plan", TOPICS["/move_base/NavfnROS/plan"], late,
                 msgs.path(straight_plan(0.0, 0.0), late)))
    bag = write_bag(tmp_path / "late.bag", 1, recs, msgs)
    with pytest.raises(BagError, match="no scan on /scan comes after a message on each of"):
        observe_bag(bag, tmp_path / "x.parquet")
    assert not (tmp_path / "x.parquet").exists()


def test_custom_topic_names(tmp_path: Path, scene: list[Step]) -> None:
    msgs = Messages(Stores.ROS2_HUMBLE)
    rename = {"/scan": "/front/scan", "/odom": "/odometry/filtered",
              COSTMAP: "/local_costmap/costmap", "/move_base/NavfnROS/plan": "/plan"}
    recs = [(rename[t], mt, s, m) for t, mt, s, m in scene_records(scene[:8], msgs)]
    bag = write_bag(tmp_path / "named", 2, recs, msgs)
    df = observe_bag(bag, tmp_path / "x.parquet", scan_topic="/front/scan", odom_topic="/odometry/filtered",
                     costmap_topic="/local_costmap/costmap", plan_topic="/plan")
    assert len(df) == 6


def test_unwritable_output(tmp_path: Path, scene: list[Step]) -> None:
    msgs = Messages(Stores.ROS1_NOETIC)
    bag = write_bag(tmp_path / "ok.bag", 1, scene_records(scene[:6], msgs), msgs)
    target = tmp_path / "taken"
    (target / "inside").mkdir(parents=True)  # a non-empty directory where the file should go
    with pytest.raises(BagError, match=r"ok\.bag: cannot write .*taken"):
        observe_bag(bag, target)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ok.bag", "taken"]


def test_bag_flags_scans_without_a_return(tmp_path: Path, scene: list[Step]) -> None:
    # the last two scans come back blind: all +inf, then range_max below range_min (a broken driver)
    blind_inf = Scan(np.full_like(scene[-2].scan.ranges, np.inf), scene[-2].scan.angle_min_rad,
                     scene[-2].scan.angle_increment_rad, scene[-2].scan.range_min_m, scene[-2].scan.range_max_m)
    blind_max = Scan(scene[-1].scan.ranges, scene[-1].scan.angle_min_rad, scene[-1].scan.angle_increment_rad,
                     1.0, 0.5)
    steps = [*scene[:-2], dataclasses.replace(scene[-2], scan=blind_inf),
             dataclasses.replace(scene[-1], scan=blind_max)]
    msgs = Messages(Stores.ROS1_NOETIC)
    df = observe_bag(write_bag(tmp_path / "blind.bag", 1, scene_records(steps, msgs), msgs), tmp_path / "o.parquet")
    assert df["scan_valid"].tolist() == [1.0] * (len(df) - 2) + [0.0, 0.0]
    assert df["safety"].iloc[-2:].isna().all() and df["d_obs"].iloc[-2:].isna().all()
    assert df["safety"].iloc[:-2].notna().all()
