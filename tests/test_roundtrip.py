"""Every writer, written and read back (tests/helpers.py): the same triangles,
normals, colours, uvs and instance transforms as the Scene."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.helpers import FORMATS, HALF, SCENES, assert_same, expected, planet_scene, write_read


@pytest.mark.parametrize("scene", sorted(SCENES))
@pytest.mark.parametrize("fmt", FORMATS)
def test_write_read(fmt: str, scene: str, tmp_path: Path) -> None:
    s = SCENES[scene]()
    got = write_read(fmt, s, tmp_path)
    assert_same(got, expected(s), rotation_atol=HALF if fmt.startswith("usd") else 0.0)


@pytest.mark.parametrize("fmt", ["glb", "gltf"])
def test_plain_node_instances_read_back(fmt: str, tmp_path: Path) -> None:
    s = planet_scene(instancing="nodes")
    assert_same(write_read(fmt, s, tmp_path), expected(s))
