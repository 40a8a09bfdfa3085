"""Shared fixtures: tiny hand-made maps and the shared real data (skipped when absent)."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED_DATA = (REPO / ".." / "shared" / "data").resolve()
OFFICE_FLOORS = SHARED_DATA / "floorplans" / "offices"


def shared_floors() -> list[Path]:
    return sorted(OFFICE_FLOORS.glob("*.xml")) if OFFICE_FLOORS.is_dir() else []


needs_floors = pytest.mark.skipif(
    not shared_floors(), reason=f"shared office/school floors not found at {OFFICE_FLOORS}"
)


def floorplan_xml(spaces: list[tuple[str, str, list[tuple[int, int]]]],
                  portals: list[tuple[str, str, str, tuple[int, int], str]],
                  *, scale: str | None = "<scale><represented_distance><value>10</value><um>pixel</um>"
                  "</represented_distance><real_distance><value>90</value><um>cm</um></real_distance></scale>",
                  missing_segments: tuple[str, ...] = ()) -> str:
    """A floor-plan XML document: ``spaces`` = (id, label, polygon px), ``portals`` =
    (segment id, space a, space b, point px, "EXPLICIT"|"IMPLICIT")."""
    parts = ['<?xml version="1.0" encoding="UTF-8"?>', '<building id="b1"><name>test</name>']
    if scale:
        parts.append(scale)
    parts.append("<building_type><main_type>OFFICE</main_type></building_type><floor><spaces>")
    for sid, label, poly in spaces:
        parts.append(f'<space id="{sid}"><labels><type>R</type><label>{label}</label></labels>')
        parts.append("<bounding_polygon>" + "".join(f'<point x="{x}" y="{y}"/>' for x, y in poly)
                     + "</bounding_polygon><space_representation>")
        for seg, a, b, (px, py), kind in portals:
            if sid in (a, b) and seg not in missing_segments:
                parts.append(f'<linesegment id="{seg}"><point x="{px}" y="{py}"/><point x="{px}" y="{py}"/>'
                             f"<class>PORTAL</class><type>{kind}</type></linesegment>")
        parts.append("</space_representation><portals>")
        for seg, a, b, _, kind in portals:
            if sid in (a, b):
                parts.append(f"<portal><linesegment>{seg}</linesegment><class>HORIZONTAL</class>"
                             f"<type>{kind}</type><direction>BOTH</direction>"
                             f"<target><id>{a}</id><id>{b}</id></target></portal>")
        parts.append("</portals></space>")
    parts.append("</spaces></floor></building>")
    return "\n".join(parts)


# Three rooms in a row (each 4.5 m x 2.7 m at 0.09 m/px): office | corridor | corridor,
# a door between office and corridor A, an open cut between the two corridors, and a
# kitchen below corridor A with no portal at all.
TINY_SPACES = [
    ("s_office", "OFFICE", [(0, 0), (50, 0), (50, 30), (0, 30)]),
    ("s_corr_a", "CORRIDOR", [(50, 0), (100, 0), (100, 30), (50, 30)]),
    ("s_corr_b", "CORRIDOR", [(100, 0), (150, 0), (150, 30), (100, 30)]),
    ("s_kitchen", "KITCHEN", [(50, 30), (100, 30), (100, 60), (50, 60)]),
]
TINY_PORTALS = [
    ("p_door", "s_office", "s_corr_a", (50, 15), "EXPLICIT"),
    ("p_cut", "s_corr_a", "s_corr_b", (100, 15), "IMPLICIT"),
]


@pytest.fixture
def tiny_floor(tmp_path: Path) -> Path:
    path = tmp_path / "tiny.xml"
    path.write_text(floorplan_xml(TINY_SPACES, TINY_PORTALS))
    return path


# Two routes from office 1 (left) to office 2 (right): through the kitchen (top, short) or
# the corridor (bottom); image pixels at 0.09 m each; a desk in each office, a bookcase, a sink.
TWO_ROUTES_SPACES = [
    ("a", "OFFICE", [(0, 0), (40, 0), (40, 40), (0, 40)]),
    ("k", "KITCHEN", [(40, 0), (80, 0), (80, 18), (40, 18)]),
    ("c", "CORRIDOR", [(40, 22), (80, 22), (80, 40), (40, 40)]),
    ("d", "OFFICE", [(80, 0), (120, 0), (120, 40), (80, 40)]),
]
TWO_ROUTES_PORTALS = [("ak", "a", "k", (40, 9), "EXPLICIT"), ("kd", "k", "d", (80, 9), "EXPLICIT"),
                      ("ac", "a", "c", (40, 31), "EXPLICIT"), ("cd", "c", "d", (80, 31), "EXPLICIT")]


def two_routes_map(tmp_path: Path):
    """The two-routes floor imported (with its graph), furnished by hand."""
    from intellimove.core.semantic_map import ObjectInstance
    from intellimove.pipeline import import_floorplan

    path = tmp_path / "two_routes.xml"
    path.write_text(floorplan_xml(TWO_ROUTES_SPACES, TWO_ROUTES_PORTALS))
    smap, _ = import_floorplan(path)
    return smap.with_objects([
        ObjectInstance("desk#1", "desk", 10.0, 2.5, size=(1.2, 0.6, 0.75), room=4),
        ObjectInstance("desk#2", "desk", 1.0, 1.0, size=(1.2, 0.6, 0.75), room=1),
        ObjectInstance("bookcase#1", "bookcase", 0.6, 2.8, room=1),
        ObjectInstance("sink#1", "sink", 5.4, 3.0, room=2),
    ])


# A tiny Matterport3D house: two 3 m x 3 m regions (kitchen and `code`) joined by `portal`,
# a fridge and a bed.
TINY = """ASCII 1.1
H  tiny  -  0 0 8 2 0 3 3 2 {n_portals} 1  0 0 0 0 0  0 0 0  6 3 3  0 0 0 0 0
L  0  2  -  3 1.5 0  0 0 0  6 3 3  0 0 0 0 0
R  0 0  0 0  k  1.5 1.5 0  0 0 0  2.9 3 2.5  2.5  0 0 0 0
R  1 0  0 0  {code}  4.5 1.5 0  3.05 0 0  6 3 2.5  2.5  0 0 0 0
S  0 0  0  F  1.5 1.5 0  0 0 1  0 0 0  2.9 3 0  0 0 0 0 0
S  1 1  0  F  4.5 1.5 0  0 0 1  3.05 0 0  6 3 0  0 0 0 0 0
V  0 0  F  0 0 0  0 0 1  0 0 0
V  1 0  F  2.9 0 0  0 0 1  0 0 0
V  2 0  F  2.9 3 0  0 0 1  0 0 0
V  3 0  F  0 3 0  0 0 1  0 0 0
V  4 1  F  3.05 0 0  0 0 1  0 0 0
V  5 1  F  6 0 0  0 0 1  0 0 0
V  6 1  F  6 3 0  0 0 1  0 0 0
V  7 1  F  3.05 3 0  0 0 1  0 0 0
{portal}C  0  1 wall  1 wall  0 0 0 0 0
C  1  2 refrigerator  37 appliances  0 0 0 0 0
C  2  3 bed  11 bed  0 0 0 0 0
O  0 0 1  0.5 2.5 0.9  0 0 1  1 0 0  0.9 0.4 0.35  0 0 0 0 0 0 0 0
O  1 1 2  4.5 1.5 0.3  0 0 1  0 1 0  0.3 1.0 0.8  0 0 0 0 0 0 0 0
O  2 0 0  1.5 0 1  0 0 1  1 0 0  1.2 1.5 0.1  0 0 0 0 0 0 0 0
"""
PORTAL = "P  0 0 1  -  2.85 1.0 0  3.15 1.9 2.1  0 0 0 0\n"


def tiny_house(code: str = "b", portal: str = PORTAL) -> str:
    """The tiny house, its H line counting what it holds."""
    return TINY.format(code=code, portal=portal, n_portals=portal.count("\n"))


@pytest.fixture
def serve():
    """``serve(services, token=None)`` -> a started ``servicekit.LiveServer`` on 127.0.0.1 (an
    ephemeral port), stopped after the test."""
    from intellimove.service import create_app
    from servicekit import LiveServer

    started = []

    def start(services, *, token=None):
        server = LiveServer(create_app(services, token=token)).__enter__()
        started.append(server)
        return server

    yield start
    for server in started:
        server.__exit__()
