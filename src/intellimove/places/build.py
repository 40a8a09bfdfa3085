"""Rebuild the shipped priors (and the room categorizer) from the real data.

Run from the repository root, with the shared data beside it::

    python -m intellimove.places.build ../shared/data

It reads ``discovery/procthor_object_room.csv``, ``discovery/housekeep_object_room.csv``,
the R2V plans in ``floorplans/r2v/`` and the office/school floors in
``floorplans/offices/``, and writes ``src/intellimove/places/data/priors.json`` and
``categorizer.json`` atomically (the package's own copies; pass ``--out`` to write
elsewhere). The same inputs give the same ``priors.json`` byte for byte; the fitted weights in
``categorizer.json`` agree to about 1e-4 between runs (multi-threaded BLAS sums in a varying
order). ``--vectors`` also distils ``static_vectors.npz`` (needs the ``[embed]`` extra).
"""

from __future__ import annotations

import argparse
import csv
import json
import os
from collections import Counter, defaultdict
from collections.abc import Iterable
from contextlib import AbstractContextManager
from pathlib import Path
from typing import Any

from ..core.errors import MapFormatError
from ..core.semantic_map import SemanticMap
from ..core.vocabulary import normal_form, normalise_label
from .priors import SCHEMA_VERSION

#: Housekeep room type -> vocabulary category (several onto one: the largest value wins).
HOUSEKEEP_ROOMS: dict[str, str] = {
    "bathroom": "bathroom", "bedroom": "bedroom", "childs room": "bedroom", "closet": "storage",
    "corridor": "corridor", "dining room": "dining room", "exercise room": "gym", "garage": "utility room",
    "home office": "office", "kitchen": "kitchen", "living room": "living room", "lobby": "lobby",
    "pantry room": "storage", "playroom": "living room", "storage room": "storage",
    "television room": "living room", "utility room": "utility room",
}
PROCTHOR_ROOMS: dict[str, str] = {"kitchen": "kitchen", "living room": "living room", "bedroom": "bedroom",
                                  "bathroom": "bathroom"}
WEIGHTS = {"procthor": 1.0, "housekeep": 0.5, "r2v": 1.0, "furnishing": 0.25}

PROVENANCE: dict[str, dict[str, str]] = {
    "procthor": {
        "title": "ProcTHOR placement annotations (procthor/databases/placement-annotations.json)",
        "url": "https://github.com/allenai/procthor", "commit": "53d5bd4c", "licence": "Apache-2.0",
        "citation": "Deitke et al., ProcTHOR: Large-Scale Embodied AI Using Procedural Generation, NeurIPS 2022",
        "value": "annotation weight / 2 (0 never, 0.5 may appear but unlikely, 1 typical)",
    },
    "housekeep": {
        "title": "Housekeep crowd annotations (cos_eor/scripts/orm/amt_data/data.npy)",
        "url": "https://github.com/yashkant/housekeep", "commit": "ff57c79",
        "licence": "MIT (Copyright (c) 2022, Yash Kant and Others)",
        "citation": "Kant et al., Housekeep: Tidying Virtual Households using Commonsense Reasoning, ECCV 2022",
        "value": "share of 10 annotators who marked a receptacle of the room type a correct place; "
                 "room types mapped onto the vocabulary, largest value per category",
    },
    "furnishing": {
        "title": "IntelliMove's synthetic furnishing table (intellimove.objects.furnish.FURNISHING)",
        "url": "", "commit": "", "licence": "MIT (this project)", "citation": "docs/furnishing.md",
        "value": "1 where the hand-made table furnishes rooms of the category with the object; synthetic, "
                 "low weight, a fallback: it speaks only for categories no real source that knows the object "
                 "covers (the only source for office, classroom and lab furniture)",
    },
    "r2v": {
        "title": "R2V vector floor plans (data/floorplan_representation/), 200-plan development sample",
        "url": "https://github.com/art-programmer/FloorplanTransformation",
        "commit": "929e7a309e300fbf1d8c77fb2277e5744cdca43e", "licence": "MIT (Copyright (c) 2018 art-programmer)",
        "citation": "Liu, Wu, Kohli, Furukawa, Raster-to-Vector: Revisiting Floorplan Transformation, ICCV 2017",
        "value": "share of the fixture's instances in rooms of the category / the largest share",
    },
}


def _rows(path: Path) -> Iterable[dict[str, str]]:
    if not path.is_file():
        raise MapFormatError(f"{path}: not found (expected the shared discovery data)")
    with path.open(newline="", encoding="utf-8") as f:
        yield from csv.DictReader(f)


def procthor_table(path: Path) -> dict[str, dict[str, float]]:
    """``object -> {category: weight / 2}``; objects whose weights are all 0 are left out."""
    table: dict[str, dict[str, float]] = defaultdict(dict)
    for n, row in enumerate(_rows(path), start=2):
        try:
            cat, count = PROCTHOR_ROOMS[row["room"]], int(row["count"])
        except (KeyError, ValueError) as err:
            raise MapFormatError(f"{path}:{n}: bad row ({err})") from None
        table[normal_form(row["object"])][cat] = count / 2.0
    return {o: {c: v for c, v in r.items() if v > 0} for o, r in sorted(table.items()) if any(r.values())}


def housekeep_table(path: Path) -> dict[str, dict[str, float]]:
    table: dict[str, dict[str, float]] = defaultdict(dict)
    for n, row in enumerate(_rows(path), start=2):
        try:
            cat = HOUSEKEEP_ROOMS[row["room"]]
            v = int(row["count"]) / int(row["n_annotations"])
        except (KeyError, ValueError, ZeroDivisionError) as err:
            raise MapFormatError(f"{path}:{n}: bad row ({err})") from None
        key = normal_form(row["object"])
        table[key][cat] = max(table[key].get(cat, 0.0), v)
    return {o: {c: round(v, 4) for c, v in r.items() if v > 0} for o, r in sorted(table.items()) if any(r.values())}


def r2v_maps(folder: Path) -> list[SemanticMap]:
    """Every R2V plan of ``folder`` rasterised (semantic maps without graph edges)."""
    from ..importers.r2v import rasterise_wallplan
    from ..io.floorplan_r2v import read_r2v

    return [rasterise_wallplan(read_r2v(p)).map for p in sorted(folder.glob("*.txt"))]


def fixture_table(maps: Iterable[SemanticMap]) -> tuple[dict[str, dict[str, float]], dict[str, int]]:
    """``fixture -> {category: share / largest share}`` from the objects of labelled rooms,
    and the number of instances counted per fixture."""
    counts: dict[str, Counter[str]] = defaultdict(Counter)
    for smap in maps:
        for o in smap.objects.values():
            if o.room is None:
                continue
            room = smap.rooms[o.room]
            cat = normalise_label(room.label) if room.label else None
            if cat:
                counts[normal_form(o.label)][cat] += 1
    table = {}
    for label, cnt in sorted(counts.items()):
        top = max(cnt.values())
        table[label] = {c: round(v / top, 4) for c, v in sorted(cnt.items())}
    return table, {k: sum(v.values()) for k, v in sorted(counts.items())}


def furnishing_table() -> tuple[dict[str, dict[str, float]], list[str]]:
    from ..objects.furnish import FURNISHING

    table: dict[str, dict[str, float]] = defaultdict(dict)
    for cat, items in FURNISHING.items():
        for item in items:
            table[normal_form(item.label)][cat] = 1.0
    return {o: dict(sorted(r.items())) for o, r in sorted(table.items())}, sorted(FURNISHING)


def build_priors(data: Path, r2v: list[SemanticMap] | None = None) -> dict[str, Any]:
    """The priors document (see :mod:`intellimove.places.priors`) from the shared data folder."""
    disc = data / "discovery"
    maps = r2v if r2v is not None else r2v_maps(data / "floorplans" / "r2v")
    fixtures, n_fix = fixture_table(maps)
    furn, furn_cats = furnishing_table()
    r2v_cats = sorted({c for row in fixtures.values() for c in row} |
                      {c for c in (normalise_label(r.label) for m in maps for r in m.rooms.values() if r.label)
                       if c is not None})
    sources = {
        "procthor": {**PROVENANCE["procthor"], "weight": WEIGHTS["procthor"],
                     "categories": list(PROCTHOR_ROOMS.values()),
                     "objects": procthor_table(disc / "procthor_object_room.csv")},
        "housekeep": {**PROVENANCE["housekeep"], "weight": WEIGHTS["housekeep"],
                      "categories": sorted(set(HOUSEKEEP_ROOMS.values())), "room_map": HOUSEKEEP_ROOMS,
                      "objects": housekeep_table(disc / "housekeep_object_room.csv")},
        "r2v": {**PROVENANCE["r2v"], "weight": WEIGHTS["r2v"], "categories": r2v_cats,
                "plans": len(maps), "instances": n_fix, "objects": fixtures},
        "furnishing": {**PROVENANCE["furnishing"], "weight": WEIGHTS["furnishing"], "fallback": True,
                       "categories": furn_cats, "objects": furn},
    }
    return {"schema_version": SCHEMA_VERSION,
            "built_by": "python -m intellimove.places.build ../shared/data",
            "note": "object keys are intellimove.core.vocabulary.normal_form labels; values in [0, 1]",
            "sources": sources}


def _write_json(doc: dict[str, Any], path: Path) -> None:
    from ..io.atomic import atomic_file

    with atomic_file(path, "w") as f:
        f.write(json.dumps(doc, indent=1) + "\n")


VECTOR_DIMS = 128


def distill_static_vectors(dims: int = VECTOR_DIMS) -> dict[str, Any]:
    """Static token vectors from the MiniLM model (needs the ``[embed]`` extra).

    Each WordPiece token of letters/digits (and each ``##`` continuation piece) is encoded
    alone as ``[CLS] token [SEP]`` by the full model and mean-pooled, as sentence-transformers
    pools (the Model2Vec recipe); the unit vectors are centred, projected on their first
    ``dims`` principal axes and stored as int8 with one float scale per token.
    """
    import re

    import numpy as np

    from .minilm import default_model_dir, load_encoder

    enc = load_encoder()
    vocab = (default_model_dir() / "vocab.txt").read_text(encoding="utf-8").split("\n")
    keep = [i for i, t in enumerate(vocab) if re.fullmatch(r"(##)?[a-z0-9]+", t)]
    cls_id, sep_id = vocab.index("[CLS]"), vocab.index("[SEP]")
    vecs = np.zeros((len(keep), enc.hidden), np.float32)
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - part of [embed]
        import contextlib

        def threadpool_limits(_n: int) -> AbstractContextManager[None]:
            return contextlib.nullcontext()
    with threadpool_limits(1):
        for s in range(0, len(keep), 256):
            idx = keep[s:s + 256]
            ids = np.array([[cls_id, i, sep_id] for i in idx], np.int64)
            h = enc._forward(ids, np.ones(ids.shape, np.float32)).mean(axis=1)
            vecs[s:s + 256] = h / np.linalg.norm(h, axis=1, keepdims=True)
    centred = vecs - vecs.mean(axis=0)
    _, sv, vt = np.linalg.svd(centred, full_matrices=False)
    proj = centred @ vt[:dims].T
    scale = np.abs(proj).max(axis=1) / 127.0
    q = np.round(proj / scale[:, None]).astype(np.int8)
    return {"tokens": np.array([vocab[i] for i in keep]), "vectors": q, "scales": scale.astype(np.float32),
            "explained": float((sv[:dims] ** 2).sum() / (sv ** 2).sum())}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m intellimove.places.build", description=__doc__.split("\n")[0])
    ap.add_argument("data", type=Path, help="the shared data folder (holds discovery/ and floorplans/)")
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "data", help="output folder")
    ap.add_argument("--vectors", action="store_true",
                    help="also distil the static token vectors (needs the [embed] extra; minutes of CPU)")
    args = ap.parse_args(argv)
    if args.vectors:
        import numpy as np

        from ..io.atomic import atomic_file

        v = distill_static_vectors()
        with atomic_file(args.out / "static_vectors.npz") as f:
            np.savez_compressed(f, tokens=v["tokens"], vectors=v["vectors"], scales=v["scales"])
        print(f"wrote {args.out / 'static_vectors.npz'} ({len(v['tokens'])} tokens, "
              f"{v['explained']:.1%} of the variance kept)")
    from .categorize import build_categorizer_document

    maps = r2v_maps(args.data / "floorplans" / "r2v")
    priors = build_priors(args.data, maps)
    os.makedirs(args.out, exist_ok=True)
    _write_json(priors, args.out / "priors.json")
    _write_json(build_categorizer_document(args.data, maps, priors), args.out / "categorizer.json")
    print(f"wrote {args.out / 'priors.json'} and {args.out / 'categorizer.json'}")  # a script, not the library
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
