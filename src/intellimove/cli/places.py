"""Verbs of the place layer: ``rank-rooms`` (discovery scores), ``categorize`` (room categories)."""

from __future__ import annotations

import json
import time
from pathlib import Path

import click
from rich.table import Table

from ..core.errors import IntelliMoveError
from ..places.backends import RANKER_NAMES, make_ranker
from ..places.categorize import DOMAINS, categorize_rooms
from ._output import PATH, err, keyword_default, out


@click.command("rank-rooms")
@click.argument("obj", metavar="OBJECT")
@click.option("--rooms", required=True, help='Comma-separated room categories, e.g. "kitchen,bathroom,bedroom".')
@click.option("--ranker", "ranker_name", type=click.Choice(RANKER_NAMES), default=keyword_default(make_ranker, "name"),
              show_default=True, help="Discovery backend (embedding needs [embed]; llm needs INTELLIMOVE_LLM_*).")
@click.option("--json", "as_json", is_flag=True, help='Print [{"room": ..., "score": ...}, ...].')
def rank_rooms(obj: str, rooms: str, ranker_name: str, as_json: bool) -> None:
    """Rank ROOMS by how likely they hold OBJECT, best first."""
    from ..pipeline import rank_room_names
    from ..planning.goals import MAX_GOAL_LENGTH, object_label_error

    names = [n.strip() for n in rooms.split(",") if n.strip()]
    if not names:
        raise IntelliMoveError("--rooms names no room")
    long = next((n for n in names if len(n) > MAX_GOAL_LENGTH), None)
    if long is not None:
        raise IntelliMoveError(f"--rooms: {long[:40]!r}... is {len(long):,} characters long; a room category may "
                               f"have at most {MAX_GOAL_LENGTH}")
    if len(set(names)) != len(names):
        raise IntelliMoveError(f"--rooms names a room twice: {rooms!r}")
    if not obj.strip():
        raise IntelliMoveError("OBJECT is empty")
    ranker = make_ranker(ranker_name)
    problem = object_label_error(obj, ranker)  # before the clock: what it loads is no ranking time
    if problem is not None:
        raise problem
    t0 = time.perf_counter()
    ranked = rank_room_names(ranker, obj, names)
    dt = (time.perf_counter() - t0) * 1000
    if as_json:
        out.print_json(json.dumps([{"room": name, "score": round(s, 6)} for name, s in ranked]))
        return
    table = Table(title=f"where is a {obj}? ({ranker_name}, {dt:.2f} ms)", show_edge=False, pad_edge=False)
    table.add_column("room")
    table.add_column("score", justify="right")
    for name, s in ranked:
        table.add_row(name, f"{s:.3f}")
    out.print(table)
    note = getattr(ranker, "last_error", None)
    if note:
        err.print(f"intellimove: note: llm failed ({note}); scores are the offline ranker's", markup=False)


@click.command("categorize")
@click.argument("bundle", type=PATH)
@click.option("-o", "--output", type=PATH, help="Bundle to write (default: BUNDLE itself, replaced atomically).")
@click.option("--all", "all_rooms", is_flag=True, help="Re-score every room, not just those of category 'room'.")
@click.option("--domain", type=click.Choice(DOMAINS), help="Model to use (default: from the bundle's building type).")
def categorize(bundle: Path, output: Path | None, all_rooms: bool, domain: str | None) -> None:
    """Fill in (or with --all re-score) the room categories of BUNDLE."""
    from ..io.bundle import check_bundle_path, load_bundle, save_bundle

    check_bundle_path(output or bundle, "-o/--output" if output else "BUNDLE")
    smap = load_bundle(bundle)
    new = categorize_rooms(smap, domain=domain, all_rooms=all_rooms)
    save_bundle(new, output or bundle)
    probs = new.provenance["categorisation"]["rooms"]
    table = Table(title=f"{bundle} ({new.provenance['categorisation']['domain']} model)", show_edge=False,
                  pad_edge=False)
    basis = new.provenance["categorisation"].get("basis", {})
    for col in ("id", "name", "was", "category", "from", "p", "next best"):
        table.add_column(col, justify="right" if col in ("id", "p") else "left")
    for rid, r in new.rooms.items():
        ps = [kv for kv in probs[str(rid)].items() if kv[0] != r.category]
        runner = f"{ps[0][0]} {ps[0][1]:.2f}" if ps else ""
        p = probs[str(rid)].get(r.category)
        table.add_row(str(rid), r.name, smap.rooms[rid].category, r.category, basis.get(str(rid), "kept"),
                      "-" if p is None else f"{p:.2f}", runner)
    out.print(table)
    changed = new.provenance["categorisation"]["changed"]
    out.print(f"{len(changed)} room(s) changed category; wrote {output or bundle}/")
