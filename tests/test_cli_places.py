"""The place commands through the real CLI: rank-rooms, categorize, R2V import."""

import json

from PIL import Image

from test_cli import assert_one_line_error, run

R2V = [
    "0\t0\t200\t0\twall\t1\t1", "200\t0\t200\t150\twall\t1\t1", "200\t150\t0\t150\twall\t1\t1",
    "0\t150\t0\t0\twall\t1\t1", "100\t0\t100\t150\twall\t1\t1", "100\t50\t100\t90\tdoor\t1\t1",
    "0\t60\t0\t100\tdoor\t2\t1", "30\t60\t70\t80\tbedroom\t1\t1", "130\t100\t170\t120\trestroom\t1\t1",
    "120\t20\t160\t40\ttoilet\t1\t1",
]


def test_rank_rooms_text_and_json():
    proc = run("rank-rooms", "toilet", "--rooms", "kitchen,bathroom,bedroom,living room")
    assert proc.returncode == 0, proc.stderr
    lines = [ln for ln in proc.stdout.splitlines() if "│" in ln]
    assert lines[0].split("│")[0].strip() == "bathroom"
    proc = run("rank-rooms", "coffee mug", "--rooms", "kitchen,bathroom,bedroom,living room", "--json")
    ranked = json.loads(proc.stdout)
    assert ranked[0]["room"] == "kitchen" and set(ranked[0]) == {"room", "score"}
    assert abs(sum(r["score"] for r in ranked) - 1.0) < 1e-4
    assert [r["score"] for r in ranked] == sorted((r["score"] for r in ranked), reverse=True)


def test_rank_rooms_errors(monkeypatch):
    assert_one_line_error(run("rank-rooms", "bokcasse", "--rooms", "kitchen,bathroom"), "knows nothing",
                          "bokcasse")
    assert_one_line_error(run("rank-rooms", "mug", "--rooms", ","), "names no room")
    assert_one_line_error(run("rank-rooms", "mug", "--rooms", "kitchen,kitchen"), "twice")
    monkeypatch.delenv("INTELLIMOVE_LLM_BASE_URL", raising=False)
    assert_one_line_error(run("rank-rooms", "mug", "--rooms", "kitchen", "--ranker", "llm"),
                          "INTELLIMOVE_LLM_BASE_URL")


def test_import_r2v_render_plan_categorize(tmp_path):
    plan_file = tmp_path / "flat.txt"
    plan_file.write_text("\n".join(ln + "\t" for ln in R2V) + "\n")
    bundle = tmp_path / "flat"
    proc = run("import-floorplan", plan_file, "-o", bundle)
    assert proc.returncode == 0, proc.stderr
    assert "scale        : 50.0 px/m" in proc.stdout and "1 between rooms" in proc.stdout
    info = json.loads(run("info", bundle, "--json").stdout)
    assert info["rooms"] == 2 and info["doors"] == 1 and info["object_labels"] == {"toilet": 1}
    assert info["provenance"]["importer"] == "floorplan-r2v"
    proc = run("render", bundle, "-o", tmp_path / "flat.png")
    assert proc.returncode == 0, proc.stderr
    with Image.open(tmp_path / "flat.png") as img:
        assert img.width > 500
    proc = run("plan", bundle, "--from", "bedroom 1", "--to", "toilet", "--json")
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["semantic_path"][-1] == "object:toilet#1"
    proc = run("plan", bundle, "--from", "bedroom 1", "--to", "toothbrush", "--json")  # not in the map
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert doc["mode"] == "discovery" and doc["ranked_rooms"][0]["category"] == "bathroom"
    assert_one_line_error(run("plan", bundle, "--from", "bedroom 1", "--to", "toothbrush", "--ranker", "furnishing"),
                          "toothbrush")
    proc = run("categorize", bundle, "--all", "-o", tmp_path / "again")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((tmp_path / "again" / "semantic.json").read_text())
    assert doc["provenance"]["categorisation"]["all_rooms"] is True
    cat = doc["provenance"]["categorisation"]
    assert set(cat["rooms"]) == {str(r["id"]) for r in doc["rooms"]}
    before = {r["id"]: r["category"] for r in json.loads((bundle / "semantic.json").read_text())["rooms"]}
    assert sorted(cat["changed"]) == sorted(r["id"] for r in doc["rooms"] if r["category"] != before[r["id"]])
    assert all(r["category"] == max(cat["rooms"][str(r["id"])].items(), key=lambda kv: kv[1])[0]
               for r in doc["rooms"])


def test_categorize_errors(tmp_path):
    assert_one_line_error(run("categorize", tmp_path / "none"), "none")
    bad = tmp_path / "bad.txt"
    bad.write_text("0\t0\t10\twall\t1\t1\n")
    assert_one_line_error(run("import-floorplan", bad, "-o", tmp_path / "out"), "bad.txt:1", "7 tab-separated")
    assert not (tmp_path / "out").exists()
