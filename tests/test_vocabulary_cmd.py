"""``objsearch vocabulary``: the room types, object classes and targets a priors file knows."""

from __future__ import annotations

import json

from click.testing import CliRunner

from objsearch.names import known_names
from objsearch.priors import load_priors
from objsearch.vocabulary import Vocabulary, load_vocabulary
from objsearch_cli.main import cli

from .conftest import write_priors


def _run(*args):
    return CliRunner().invoke(cli, ["vocabulary", *[str(a) for a in args]])


def test_the_shipped_vocabulary_lists_rooms_classes_and_targets_with_aliases():
    r = _run()
    assert r.exit_code == 0, r.output
    lines = r.stdout.splitlines()
    assert lines[0].startswith("# priors ") and lines[0].endswith("priors/vocabulary.yaml")
    rows = {line.split("  ")[0]: " ".join(line.split()[len(line.split("  ")[0].split()):]) for line in lines
            if line and not line.startswith("#")}
    assert rows["kitchen"] == "counted"
    assert rows["living room"].startswith("counted") and "lounge" in rows["living room"]
    assert rows["bookshelf"].startswith("proxy shelf") and "bookcase" in rows["bookshelf"]
    assert rows["cup"].startswith("object-object") and "mug" in rows["cup"]
    assert rows["kitchen counter"].startswith("support")
    heads = [line for line in lines if line.startswith("# ")]
    assert [h.split(":")[0] for h in heads[1:]] == ["# room types", "# object classes", "# targets"]
    assert heads[1].endswith("(24)")  # the shipped priors count 24 room types
    assert "cup, " in r.stdout.split("# targets")[1]
    assert r.stderr == ""


def test_json_is_what_the_priors_know_and_every_alias_maps_to_its_name():
    r = _run("--json")
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert set(doc) == {"priors", "vocabulary", "room_types", "object_classes", "targets"}
    p, vocab = load_priors(), load_vocabulary()
    rooms = {n["name"]: n for n in doc["room_types"]}
    assert {k for k, n in rooms.items() if n["how"] == "counted"} == p.givens("object-room")
    assert {n["name"] for n in doc["targets"]} == p.targets("object-room")
    classes = {n["name"]: n for n in doc["object_classes"]}
    assert p.givens("object-object") <= set(classes)
    for n in classes.values():
        if n["how"] == "proxy":
            assert n["proxy"] in classes and classes[n["proxy"]]["how"] != "proxy", n
        else:
            assert n["proxy"] is None
    for section in ("room_types", "object_classes", "targets"):
        for n in doc[section]:
            assert all(vocab.map(a) == n["name"] for a in n["aliases"]), n
            assert n["aliases"] == sorted(n["aliases"])


def test_priors_lists_what_a_given_priors_file_knows(tmp_path):
    pri = write_priors(tmp_path / "p.json", room_pairs={("cup", "kitchen"): 9, ("cup", "garage"): 1},
                       room_givens={"kitchen": 10, "garage": 10}, obj_pairs={("cup", "table"): 3},
                       obj_givens={"table": 5}, classes_room={"cup"}, classes_obj={"cup"})
    r = _run("--priors", pri, "--json")
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert doc["priors"] == str(pri)
    assert [n["name"] for n in doc["room_types"]] == ["garage", "kitchen"]
    assert [(n["name"], n["how"]) for n in doc["object_classes"]] == [("table", "object-object")]
    assert [n["name"] for n in doc["targets"]] == ["cup"]
    assert doc["targets"][0]["aliases"] == ["mug"]  # the shipped vocabulary's
    r = _run("--priors", tmp_path / "missing.json")
    assert r.exit_code == 1 and r.stderr.strip().splitlines() == [r.stderr.strip()] and "missing.json" in r.stderr


def test_proxies_follow_their_chain_to_a_known_name(tmp_path):
    pri = load_priors(write_priors(tmp_path / "p.json", room_pairs={("cup", "kitchen"): 9},
                                   room_givens={"kitchen": 10}, obj_pairs={("cup", "dining table"): 3},
                                   obj_givens={"dining table": 5}, classes_room={"cup"}, classes_obj={"cup"}))
    pri.proxies = {"nightstand": "side table", "side table": "dining table", "dining room": "kitchen",
                   "attic": "loft", "loft": "attic"}  # a cycle leads nowhere: not listed
    names = known_names(pri, Vocabulary(aliases={"night stand": "nightstand"}))
    assert [(n.name, n.how, n.proxy) for n in names["room_types"]] == [("dining room", "proxy", "kitchen"),
                                                                        ("kitchen", "counted", None)]
    assert [(n.name, n.proxy, n.aliases) for n in names["object_classes"]] == [
        ("dining table", None, ()), ("nightstand", "dining table", ("night stand",)),
        ("side table", "dining table", ())]


def test_vocabulary_help_has_an_example():
    r = CliRunner().invoke(cli, ["vocabulary", "--help"])
    assert r.exit_code == 0 and "objsearch vocabulary --json" in r.output and "--priors" in r.output
