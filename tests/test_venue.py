from pathlib import Path

import pytest

from g2g_build import venue
from g2g_build.errors import VenueError
from tests.conftest import MINI

TEXT = (MINI / "venue.toml").read_text()


def parse(text, root=MINI):
    return venue.parse_venue(text, Path("venues/mini/venue.toml"), root)


def test_parses_the_mini_venue():
    spec = parse(TEXT)
    assert [f.id for f in spec.floors] == ["A", "B"]
    assert spec.floors[0].grid == (20, 20) and spec.floors[0].rule == "majority"
    assert [p.id for p in spec.pois] == ["desk", "cafe", "shop", "wc"]
    assert spec.pois[0].kiosk and spec.pois[1].aliases == ("coffee",)
    assert spec.portals[1].kind == "elevator" and spec.portals[1].cost_m == 15


@pytest.mark.parametrize("edit, message", [
    (lambda t: t.replace('cell_size_m = 1.0', 'cell_size_m = '), r"venue.toml: TOML syntax error: .*line 4"),
    (lambda t: t.replace('title = ', 'titel = '), r"titel: unknown key; did you mean 'title'\?"),
    (lambda t: t.replace('image = "b.png"', 'image = "nope.png"'), r"floors\[1\].image = 'nope.png': file not found"),
    (lambda t: t.replace('image = "b.png"', 'image = "../../etc/passwd"'), r"floors\[1\].image = .*inside the venue folder"),
    (lambda t: t.replace('grid = [20, 20]\nordinal', 'grid = [20]\nordinal'), r"floors\[1\].grid = \[20\]: expected a list of 2 integers"),
    (lambda t: t.replace('id = "shop"', 'id = "cafe"'), r"pois\[2\].id = 'cafe': duplicate id, ignoring case \(also pois\[1\]\)"),
    (lambda t: t.replace('floor = "B"\ncell = [10, 15]', 'floor = "Z"\ncell = [10, 15]'), r"pois\[2\].floor = 'Z': no such floor"),
    (lambda t: t.replace('cell = [10, 15]', 'cell = [10, 25]'), r"pois\[2\].cell = \[10, 25\]: outside floor 'B' grid of 20 x 20"),
    (lambda t: t.replace('["A", 2, 17], ["B", 2, 17]', '["A", 2, 17], ["Q", 2, 17]'), r"portals\[0\].cells\[1\] = 'Q': no such floor"),
    (lambda t: t.replace('kind = "stairs"', 'kind = "teleporter"'), r"portals\[0\].kind = 'teleporter': expected one of"),
    (lambda t: t.replace('cell_size_m = 1.0', 'cell_size_m = "big"'), r"cell_size_m = 'big': expected int or float"),
])
def test_bad_input_names_file_field_and_value(edit, message):
    with pytest.raises(VenueError, match=message) as err:
        parse(edit(TEXT))
    assert err.value.exit_code == 2
    assert str(err.value).startswith("venues/mini/venue.toml: ")
    assert "\n" not in str(err.value)


def test_poi_in_a_wall_fails_or_snaps(caplog):
    import numpy as np
    from g2g_build.model import Grid
    spec = parse(TEXT.replace("cell = [16, 3]", "cell = [10, 3]"))   # row 10 of A is a wall
    grids = {f: Grid(f, np.ones((20, 20), bool), (0, 0, 20, 20), (1, 1)) for f in "AB"}
    wall = np.ones((20, 20), bool)
    wall[10, :15] = False
    grids["A"] = Grid("A", wall, (0, 0, 20, 20), (1, 1))
    with pytest.raises(VenueError, match=r"pois\[1\].cell = \[10, 3\]: 'cafe' is on a blocked cell"):
        venue.place_pois(spec, grids, Path("venue.toml"))
    snapped = parse(TEXT.replace("cell = [16, 3]", "cell = [10, 3]\nsnap = true"))
    placed = venue.place_pois(snapped, grids, Path("venue.toml"))
    assert placed.pois[1].cell in ((9, 3), (11, 3))
    assert "snapped" in caplog.text
