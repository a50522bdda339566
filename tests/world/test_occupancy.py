"""Maps: map_server YAML + image load/save and world <-> cell transforms."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

from ctxnav.world.errors import MapError
from ctxnav.world.occupancy import FREE, OCCUPIED, UNKNOWN, OccupancyMap, load_map, save_map


@pytest.mark.parametrize("fmt", ["pgm", "png"])
def test_trinary_round_trip_is_lossless(tmp_path, fmt):
    rng = np.random.default_rng(3)
    data = rng.choice(np.array([FREE, OCCUPIED, UNKNOWN], dtype=np.int8), size=(37, 53))
    original = OccupancyMap(data=data, resolution=0.025, origin=(-3.5, 12.25, 0.0))
    save_map(original, tmp_path / "m.yaml", image_format=fmt)
    loaded = load_map(tmp_path / "m.yaml")
    np.testing.assert_array_equal(loaded.data, original.data)
    assert loaded.resolution == 0.025
    assert loaded.origin == (-3.5, 12.25, 0.0)


def test_image_top_row_is_the_highest_y(tmp_path):
    # a single black pixel in the image's top-left corner is the cell of highest row, first column
    pixels = np.full((4, 5), 254, dtype=np.uint8)
    pixels[0, 0] = 0
    Image.fromarray(pixels).save(tmp_path / "m.pgm")
    (tmp_path / "m.yaml").write_text("image: m.pgm\nresolution: 0.5\norigin: [1.0, 2.0, 0.0]\n"
                                     "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    m = load_map(tmp_path / "m.yaml")
    assert m.data[3, 0] == OCCUPIED
    assert m.data.sum() == OCCUPIED
    x, y = m.cell_to_world(0, 3)
    assert (float(x), float(y)) == (1.25, 3.75)


def test_thresholds_and_negate_follow_map_server(tmp_path):
    # occ = (255 - p) / 255: p=0 -> 1.0 occupied, p=254 -> 0.004 free, p=205 -> 0.196 unknown
    pixels = np.array([[0, 254, 205, 100]], dtype=np.uint8)
    Image.fromarray(pixels).save(tmp_path / "m.png")
    (tmp_path / "m.yaml").write_text("image: m.png\nresolution: 1\norigin: [0, 0, 0]\nnegate: 0\n"
                                     "occupied_thresh: 0.65\nfree_thresh: 0.196\n")
    assert load_map(tmp_path / "m.yaml").data.tolist() == [[OCCUPIED, FREE, UNKNOWN, UNKNOWN]]
    (tmp_path / "m.yaml").write_text("image: m.png\nresolution: 1\norigin: [0, 0, 0]\nnegate: 1\n"
                                     "occupied_thresh: 0.65\nfree_thresh: 0.196\n")
    # negate: occ = p / 255, so 205 -> 0.80 is occupied and 100 -> 0.39 unknown
    assert load_map(tmp_path / "m.yaml").data.tolist() == [[FREE, OCCUPIED, OCCUPIED, UNKNOWN]]


def test_scale_mode_maps_between_thresholds(tmp_path):
    pixels = np.array([[0, 255, 128]], dtype=np.uint8)
    Image.fromarray(pixels).save(tmp_path / "m.png")
    (tmp_path / "m.yaml").write_text("image: m.png\nresolution: 1\norigin: [0, 0, 0]\nnegate: 0\n"
                                     "occupied_thresh: 0.65\nfree_thresh: 0.196\nmode: scale\n")
    data = load_map(tmp_path / "m.yaml").data.tolist()[0]
    occ = (255 - 128) / 255
    assert data == [OCCUPIED, FREE, round(99 * (occ - 0.196) / (0.65 - 0.196))]


@settings(max_examples=200, deadline=None)
@given(x=st.floats(-50, 50), y=st.floats(-50, 50), res=st.sampled_from([0.05, 0.1, 0.025, 1.0]),
       ox=st.floats(-10, 10), oy=st.floats(-10, 10), yaw=st.sampled_from([0.0, 0.3, -1.2, math.pi / 2]))
def test_world_cell_round_trip(x, y, res, ox, oy, yaw):
    m = OccupancyMap(data=np.zeros((2, 2), dtype=np.int8), resolution=res, origin=(ox, oy, yaw))
    col, row = m.world_to_cell(x, y)
    cx, cy = m.cell_to_world(col, row)
    # the cell centre is within half a cell diagonal of the point
    assert math.hypot(float(cx) - x, float(cy) - y) <= res * math.sqrt(0.5) + 1e-9
    # and the centre maps back to the same cell
    assert tuple(int(v) for v in m.world_to_cell(cx, cy)) == (int(col), int(row))


def test_origin_and_resolution_are_honoured_exactly():
    m = OccupancyMap(data=np.zeros((10, 10), dtype=np.int8), resolution=0.05, origin=(-2.0, 1.0, 0.0))
    assert tuple(int(v) for v in m.world_to_cell(-2.0, 1.0)) == (0, 0)
    assert tuple(int(v) for v in m.world_to_cell(-1.951, 1.049)) == (0, 0)
    assert tuple(int(v) for v in m.world_to_cell(-1.949, 1.051)) == (1, 1)
    assert tuple(int(v) for v in m.world_to_cell(-2.001, 1.0)) == (-1, 0)


def test_rotated_origin_rotates_the_grid():
    m = OccupancyMap(data=np.zeros((10, 10), dtype=np.int8), resolution=1.0, origin=(0.0, 0.0, math.pi / 2))
    # the map's x axis points along world +y
    col, row = m.world_to_cell(-0.5, 3.5)
    assert (int(col), int(row)) == (3, 0)


@pytest.mark.parametrize(("body", "match"), [
    ("image: m.pgm\norigin: [0, 0, 0]\n", "field 'resolution' is missing"),
    ("image: m.pgm\nresolution: abc\norigin: [0, 0, 0]\n", "field 'resolution' must be float"),
    ("image: m.pgm\nresolution: -1\norigin: [0, 0, 0]\n", "field 'resolution' must be a positive"),
    ("image: m.pgm\nresolution: 0.05\norigin: [0, 0]\n", "field 'origin' must be a list"),
    ("image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nmode: fancy\n", "field 'mode' must be one of"),
    ("image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nfree_thresh: 0.9\n", "free_thresh"),
    ("image: [m.pgm\nresolution: 0.05\n", "malformed YAML"),
    ("- a\n- b\n", "expected a mapping"),
    ("image: nothere.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n", "field 'image': file .*nothere.pgm not found"),
])
def test_bad_map_files_name_the_field(tmp_path, body, match):
    (tmp_path / "m.yaml").write_text(body)
    with pytest.raises(MapError, match=match):
        load_map(tmp_path / "m.yaml")


def test_corrupt_image_is_a_clear_error(tmp_path):
    (tmp_path / "m.pgm").write_bytes(b"not an image at all")
    (tmp_path / "m.yaml").write_text("image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")
    with pytest.raises(MapError, match="not a readable PGM/PNG image"):
        load_map(tmp_path / "m.yaml")


def test_missing_yaml_is_a_clear_error(tmp_path):
    with pytest.raises(MapError, match="cannot read map file"):
        load_map(tmp_path / "absent.yaml")
