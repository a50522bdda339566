"""Import a Gazebo SDF world: its static cylinders, boxes and spheres become a map and a version 2 scenario.

What is read (SDFormat 1.4-1.9, as Gazebo classic and Gazebo write it):

- ``<world>``'s ``<model>`` elements (nested models too) with ``<static>true</static>``; each link's
  ``<collision>`` geometries of kind cylinder, box or sphere. The world pose of a collision is the model
  pose ∘ link pose ∘ collision pose (nested models compose their poses the same way).
- ``<pose>``: ``x y z roll pitch yaw`` in metres and radians, ``degrees="true"`` for degrees, or
  ``rotation_format="quat_xyzw"`` with ``x y z qx qy qz qw``. A pose ``relative_to`` another frame than
  its parent cannot be resolved here: that collision is skipped and counted.
- ``<state>``: a model's state pose replaces the model's world pose and a link's state pose the link's
  world pose (Gazebo classic's ``Model::SetState`` and ``Link::SetState`` set world poses), so a world
  saved after objects were moved imports as saved.
- The scan plane: a 2D lidar sees a collision only where it crosses the plane z = ``slice_z_m``; a
  cylinder or box must stand upright (its z axis vertical) to be a circle or a rectangle in that plane.

Skipped, and counted in the report: ``<include>`` (the model's files are not here), meshes, planes,
heightmaps and other geometry, models that are not static (they may move), tilted geometry, geometry
that does not cross the scan plane. The robot is not part of the world.
"""

from __future__ import annotations

import math
import re
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ValidationError

from ctxnav.validation import first_error
from ctxnav.world.errors import ScenarioError
from ctxnav.world.occupancy import FREE, OccupancyMap, save_map
from ctxnav.world.scenario import (
    FixedBox,
    FixedCylinder,
    Scenario,
    ScenarioFile,
    check_fixed_inside,
    save_scenario,
    validate_mission,
)

try:  # defusedxml refuses entity expansion and external references; the standard parser does neither
    from defusedxml.ElementTree import ParseError, fromstring  # type: ignore[import-untyped]
except ImportError:  # pragma: no cover - depends on the environment
    from xml.etree.ElementTree import ParseError, fromstring

SLICE_Z_M = 0.3  # height of the scan plane: a 2D lidar on a small ground robot
MARGIN_M = 3.0  # free floor around the obstacles, start and goal
RESOLUTION_M = 0.05
UPRIGHT_TOL = 1e-6  # |1 - R_zz| below this: the geometry's z axis is vertical
_NAME = re.compile(r"[^A-Za-z0-9_.\-]+")

Transform = tuple[np.ndarray, np.ndarray]  # (rotation 3x3, translation 3)


@dataclass(frozen=True)
class SdfImport:
    """What an SDF world held: the fixed obstacles, the world's name and what was skipped, by reason."""

    world_name: str
    obstacles: list[FixedCylinder | FixedBox]
    skipped: Counter[str] = field(default_factory=Counter)

    def report(self) -> str:
        """Return one line: the obstacles taken and what was skipped, with counts."""
        kinds = Counter(ob.shape for ob in self.obstacles)
        plural = {"box": "boxes", "cylinder": "cylinders"}
        taken = ", ".join(f"{n} {k if n == 1 else plural[k]}" for k, n in sorted(kinds.items()))
        skipped = ", ".join(f"{n} {reason}" for reason, n in sorted(self.skipped.items())) or "nothing"
        return f"{len(self.obstacles)} obstacles ({taken or 'none'}); skipped {skipped}"


def _identity() -> Transform:
    return np.eye(3), np.zeros(3)


def _compose(a: Transform, b: Transform) -> Transform:
    """Return the transform a ∘ b (b expressed in a's frame)."""
    return a[0] @ b[0], a[0] @ b[1] + a[1]


def _rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Return the rotation of SDF's extrinsic roll-pitch-yaw (R = Rz(yaw) Ry(pitch) Rx(roll))."""
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch), math.cos(yaw),
                              math.sin(yaw))
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _quat(qx: float, qy: float, qz: float, qw: float) -> np.ndarray:
    """Return the rotation of a quaternion (normalised here)."""
    n = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    if n == 0.0:
        raise ValueError("a zero quaternion")
    x, y, z, w = qx / n, qy / n, qz / n, qw / n
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


class _Reader:
    """Walk one parsed SDF document; ``where`` prefixes every error with the file."""

    def __init__(self, where: str, slice_z_m: float) -> None:
        self.where = where
        self.slice_z = slice_z_m
        self.skipped: Counter[str] = Counter()
        self.obstacles: list[FixedCylinder | FixedBox] = []

    def fail(self, what: str) -> ScenarioError:
        return ScenarioError(f"{self.where}: {what}")

    def numbers(self, el: Any, count: int, what: str) -> list[float]:
        """Return the element's text as ``count`` finite numbers."""
        parts = (el.text or "").split()
        try:
            values = [float(p) for p in parts]
        except ValueError:
            raise self.fail(f"{what} {(el.text or '').strip()!r} is not {count} numbers (fix the file)") from None
        if len(values) != count:
            raise self.fail(f"{what} {(el.text or '').strip()!r} has {len(values)} numbers, not {count} (fix the file)")
        if not all(math.isfinite(v) for v in values):
            raise self.fail(f"{what} {(el.text or '').strip()!r} is not finite (fix the file)")
        return values

    def pose(self, el: Any, owner: str) -> Transform | None:
        """Return the element's ``<pose>`` as a transform (identity without one); None if it is relative_to
        another frame than the parent."""
        p = el.find("pose")
        if p is None:
            return _identity()
        if (p.get("relative_to") or p.get("frame") or "").strip():
            return None
        what = f"pose of {owner}"
        if p.get("rotation_format", "euler_rpy") == "quat_xyzw":
            v = self.numbers(p, 7, what)
            return _quat(*v[3:]), np.array(v[:3])
        text = p.text or ""
        v = self.numbers(p, 6, what) if text.split() else [0.0] * 6
        angles = v[3:]
        if p.get("degrees", "false").strip().lower() in ("true", "1"):
            angles = [math.radians(a) for a in angles]
        return _rpy(*angles), np.array(v[:3])

    def positive(self, el: Any, tag: str, owner: str, count: int = 1) -> list[float]:
        """Return the child ``tag``'s numbers, each > 0."""
        child = el.find(tag)
        if child is None:
            raise self.fail(f"{owner} has no <{tag}> (fix the file)")
        values = self.numbers(child, count, f"<{tag}> of {owner}")
        if not all(v > 0 for v in values):
            raise self.fail(f"<{tag}> of {owner} must be > 0, got {(child.text or '').strip()!r} (fix the file)")
        return values

    def world_pose(self, el: Any, state: Any, parent: Transform, owner: str) -> Transform | None:
        """Return a model's or link's world pose: its state pose if it has one, else parent ∘ its pose.

        None (and the skip counted) when the pose is relative to another frame.
        """
        if state is not None and state.find("pose") is not None:
            world = self.pose(state, f"{owner} in <state>")  # a state pose is the world pose
        else:
            local = self.pose(el, owner)
            world = _compose(parent, local) if local is not None else None
        if world is None:
            self.skipped["poses relative to other frames"] += 1
        return world

    def model(self, el: Any, parent: Transform, states: dict[str, Any], path: str, static: bool) -> None:
        """Take one model's collisions (and its nested models') in the world frame."""
        name = el.get("name", "?")
        path = f"{path}::{name}" if path else name
        static = static or (el.findtext("static") or "").strip().lower() in ("true", "1")
        state = states.get(path)
        world = self.world_pose(el, state, parent, f"model {path!r}")
        if world is None:
            return
        for sub in el.findall("model"):
            self.model(sub, world, states, path, static)
        self.skipped["includes"] += len(el.findall("include"))
        links = el.findall("link")
        if not static:
            if links:
                self.skipped["non-static models"] += 1
            return
        link_states = {ls.get("name"): ls for ls in state.findall("link")} if state is not None else {}
        for link in links:
            lname = link.get("name", "?")
            link_world = self.world_pose(link, link_states.get(lname), world, f"link {path}::{lname}")
            if link_world is None:
                continue
            for col in link.findall("collision"):
                self.collision(col, link_world, f"collision {path}::{lname}::{col.get('name', '?')}")

    def collision(self, el: Any, link_world: Transform, owner: str) -> None:
        """Take one collision geometry if it is a cylinder, box or sphere crossing the scan plane."""
        rel = self.pose(el, owner)
        if rel is None:
            self.skipped["poses relative to other frames"] += 1
            return
        rot, pos = _compose(link_world, rel)
        geometry = el.find("geometry")
        shape = next(iter(geometry), None) if geometry is not None else None
        if shape is None:
            self.skipped["collisions without geometry"] += 1
            return
        kind = shape.tag
        # rounded to the nanometre: composed rotations leave 1e-16 residues that would clutter the file
        x, y, z = (round(float(v), 9) for v in pos)
        upright = abs(1.0 - rot[2, 2]) < UPRIGHT_TOL
        yaw = round(math.atan2(rot[1, 0], rot[0, 0]), 12)
        if kind == "sphere":
            (r,) = self.positive(shape, "radius", owner)
            dz = self.slice_z - z
            if abs(dz) >= r:
                self.skipped["geometry off the scan plane"] += 1
                return
            self.obstacles.append(FixedCylinder(shape="cylinder", x=x, y=y, radius=math.sqrt(r * r - dz * dz),
                                                name=owner.removeprefix("collision ")))
        elif kind in ("cylinder", "box"):
            if kind == "cylinder":
                r, length = self.positive(shape, "radius", owner)[0], self.positive(shape, "length", owner)[0]
                half_h = 0.5 * length
            else:
                sx, sy, sz = self.positive(shape, "size", owner, 3)
                half_h = 0.5 * sz
            if not upright:
                self.skipped["tilted geometry"] += 1
                return
            if not z - half_h <= self.slice_z <= z + half_h:
                self.skipped["geometry off the scan plane"] += 1
                return
            name = owner.removeprefix("collision ")
            if kind == "cylinder":
                self.obstacles.append(FixedCylinder(shape="cylinder", x=x, y=y, radius=r, name=name))
            else:
                self.obstacles.append(FixedBox(shape="box", x=x, y=y, yaw=yaw, size=(sx, sy), name=name))
        elif kind == "mesh":
            self.skipped["mesh geometries"] += 1
        elif kind == "plane":
            self.skipped["plane geometries"] += 1
        else:
            self.skipped[f"{kind} geometries"] += 1


def _states(world: Any) -> dict[str, Any]:
    """Return the last ``<state>``'s model states by model path (``outer::inner`` for nested models)."""
    found: dict[str, Any] = {}
    blocks = world.findall("state")
    if not blocks:
        return found

    def walk(el: Any, prefix: str) -> Iterator[tuple[str, Any]]:
        for m in el.findall("model"):
            path = f"{prefix}::{m.get('name', '?')}" if prefix else m.get("name", "?")
            yield path, m
            yield from walk(m, path)

    for path, m in walk(blocks[-1], ""):
        found[path] = m
    return found


def read_sdf(path: str | Path, *, slice_z_m: float = SLICE_Z_M) -> SdfImport:
    """Read an SDF world file's static cylinders, boxes and spheres.

    Raises:
        ScenarioError: unreadable file, not XML, no ``<world>``, no model, a non-finite or malformed pose or
            size, or no cylinder, box or sphere to import.
    """
    path = Path(path)
    where = str(path)
    try:
        text = path.read_bytes()
    except OSError as err:
        raise ScenarioError(f"{where}: cannot read the SDF world ({err.strerror or err})") from err
    try:
        root = fromstring(text)
    except ParseError as err:
        raise ScenarioError(f"{where}: not an XML file ({err})") from None
    except Exception as err:  # defusedxml refuses entities and external references with its own errors
        raise ScenarioError(f"{where}: refused XML ({type(err).__name__}: {err})") from None
    world = root if root.tag == "world" else root.find("world")
    if root.tag not in ("sdf", "world") or world is None:
        raise ScenarioError(f"{where}: no <sdf><world> element (give a Gazebo .world or SDF world file)")
    reader = _Reader(where, slice_z_m)
    models = world.findall("model")
    includes = world.findall("include")
    reader.skipped["includes"] += len(includes)
    if not models:
        raise ScenarioError(f"{where}: no <model> in the world ({len(includes)} <include> elements, which name "
                            "model files this importer cannot read; inline the static models)")
    states = _states(world)
    for m in models:
        reader.model(m, _identity(), states, "", False)
    result = SdfImport(world_name=world.get("name") or path.stem, obstacles=reader.obstacles,
                       skipped=+reader.skipped)
    if not result.obstacles:
        raise ScenarioError(f"{where}: no static cylinder, box or sphere crosses the scan plane at z = "
                            f"{slice_z_m:g} m (skipped {result.report().split('skipped ', 1)[1]})")
    return result


def _pose_arg(text: str | None, option: str) -> tuple[float, float, float] | None:
    """Parse ``x,y,yaw`` (metres, radians)."""
    if text is None:
        return None
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise ScenarioError(f"{option}: {text!r} is not x,y,yaw (three finite numbers, metres and radians)")
    return values  # type: ignore[return-value]


def sdf_scenario(imported: SdfImport, *, start: tuple[float, float, float] | None = None,
                 goal: tuple[float, float, float] | None = None, resolution_m: float = RESOLUTION_M,
                 static: bool = False, timeout_s: float = 180.0, name: str | None = None
                 ) -> tuple[ScenarioFile, OccupancyMap]:
    """Return the scenario and the free map around an import (start and goal default to either side).

    The map is free floor covering the obstacles, start and goal with ``MARGIN_M`` around; the obstacles are
    fixed obstacles of the scenario (``static``: in the map). Without ``start``/``goal`` the robot starts
    1.5 m before the obstacles' bounding box on its left, mid-height, facing +x, and the goal is 1.5 m past
    its right side.
    """
    pts = np.concatenate([ob.extent() for ob in imported.obstacles])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    mid_y = 0.5 * (lo[1] + hi[1])
    start = start or (float(lo[0]) - 1.5, float(mid_y), 0.0)
    goal = goal or (float(hi[0]) + 1.5, float(mid_y), 0.0)
    xs = [lo[0], hi[0], start[0], goal[0]]
    ys = [lo[1], hi[1], start[1], goal[1]]
    x0, y0 = min(xs) - MARGIN_M, min(ys) - MARGIN_M
    x1, y1 = max(xs) + MARGIN_M, max(ys) + MARGIN_M
    # the origin on the grid of the resolution keeps cell edges at round coordinates
    x0, y0 = math.floor(x0 / resolution_m) * resolution_m, math.floor(y0 / resolution_m) * resolution_m
    cols, rows = int(math.ceil((x1 - x0) / resolution_m)), int(math.ceil((y1 - y0) / resolution_m))
    grid = OccupancyMap(data=np.full((rows, cols), FREE, dtype=np.int8), resolution=resolution_m,
                        origin=(round(x0, 9), round(y0, 9), 0.0))
    label = name or _NAME.sub("_", imported.world_name).strip("_") or "sdf_world"
    try:
        spec = ScenarioFile(version=2, name=label, map="map.yaml", start=start, goal=goal, timeout_s=timeout_s,
                            fixed_obstacles=imported.obstacles, fixed_obstacles_static=static, env_type=label)
    except ValidationError as err:
        loc, msg = first_error(err)
        raise ScenarioError(f"{imported.world_name}: field '{loc}': {msg}") from None
    return spec, grid


def import_sdf(world: str | Path, out_dir: str | Path, *, start: str | None = None, goal: str | None = None,
               resolution_m: float = RESOLUTION_M, slice_z_m: float = SLICE_Z_M, static: bool = False,
               timeout_s: float = 180.0) -> tuple[Path, SdfImport]:
    """Write ``scenario.yaml`` and ``map.yaml``/``map.pgm`` of an SDF world into ``out_dir``.

    ``start`` and ``goal`` are ``x,y,yaw`` strings. Nothing is written unless the scenario validates (start
    and goal off the obstacles, the goal reachable).

    Raises:
        ScenarioError: a bad world file, pose option, or a scenario that does not validate.
    """
    if not (math.isfinite(resolution_m) and resolution_m > 0):
        raise ScenarioError(f"--resolution: must be a finite number > 0, got {resolution_m}")
    if not math.isfinite(slice_z_m):
        raise ScenarioError(f"--slice-z: must be a finite number, got {slice_z_m}")
    if not (math.isfinite(timeout_s) and timeout_s > 0):
        raise ScenarioError(f"--timeout: must be a finite number > 0, got {timeout_s}")
    imported = read_sdf(world, slice_z_m=slice_z_m)
    spec, grid = sdf_scenario(imported, start=_pose_arg(start, "--start"), goal=_pose_arg(goal, "--goal"),
                              resolution_m=resolution_m, static=static, timeout_s=timeout_s)
    out = Path(out_dir)
    scenario = Scenario(spec=spec, grid_map=grid, path=out / "scenario.yaml")
    check_fixed_inside(spec, grid, scenario.path)
    validate_mission(scenario)
    save_map(grid, out / "map.yaml")
    return save_scenario(spec, out / "scenario.yaml"), imported


__all__ = ["SLICE_Z_M", "SdfImport", "import_sdf", "read_sdf", "sdf_scenario"]
