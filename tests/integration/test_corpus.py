"""Corpus manifests: the tune/test split, and tuning and reporting that keep to it."""

from __future__ import annotations

import pytest
import yaml
from click.testing import CliRunner

from objsearch.corpus import load_corpus
from objsearch.errors import InputError
from objsearch_cli.main import cli

from ..conftest import ROOT

TINY = {"rooms": "2", "size": 0.8, "density": 0.5, "targets": "cup,book", "per_target": 2}


def _manifest(tmp_path, splits, generator=TINY, name="m.yaml"):
    p = tmp_path / name
    p.write_text(yaml.safe_dump({"name": "tiny", "generator": generator, "splits": splits}))
    return p


def test_shipped_corpus_has_200_tune_200_test_and_the_example_house():
    c = load_corpus(ROOT / "corpora" / "default.yaml")
    tune, test = c.worlds("tune"), c.worlds("test")
    assert len(tune) == 200 and sum(w.generated for w in test) == 200
    assert [w.key for w in test if not w.generated] == ["small_house/world"]
    assert not {w.key for w in tune} & {w.key for w in test}
    assert [w.key for w in c.worlds("test", houses=2)] == ["s2002/house_000", "s2002/house_001", "small_house/world"]


@pytest.mark.parametrize("splits, message", [
    ({"train": [{"generate": {"seed": 1, "count": 1}}]}, "splits.train: unknown split"),
    ({"tune": [{"generate": {"seed": 1, "count": 0}}]}, "splits.tune[0].generate: expected"),
    ({"tune": [{"generate": {"seed": 1, "count": 2}}], "test": [{"generate": {"seed": 1, "count": 1, "start": 1}}]},
     "world 's1/house_001' is also in split"),
    ({"test": [{"world": "nowhere/world.yaml"}]}, "splits.test[0].world:"),
    ({"test": [{"house": 1}]}, "splits.test[0]: expected"),
])
def test_bad_manifests_name_the_field(tmp_path, splits, message):
    with pytest.raises(InputError, match=message.replace("(", r"\(").replace("[", r"\[")) as e:
        load_corpus(_manifest(tmp_path, splits))
    assert str(e.value).startswith(str(tmp_path / "m.yaml"))
    with pytest.raises(InputError, match="generator.targets: 'couch'"):
        load_corpus(_manifest(tmp_path, {"tune": [{"generate": {"seed": 1, "count": 1}}]}, {**TINY, "targets": "couch"}))


@pytest.mark.slow
def test_tune_reads_tune_and_benchmark_refuses_tuned_worlds_unless_the_header_says_so(tmp_path):
    m = _manifest(tmp_path, {"tune": [{"generate": {"seed": 1, "count": 1}}],
                             "test": [{"generate": {"seed": 2, "count": 1}}]})
    run = CliRunner().invoke
    prof = tmp_path / "tuned.yaml"
    r = run(cli, ["tune-beta", "--corpus", str(m), "--betas", "0,1,2", "--seeds", "1", "--holdout-seeds", "0",
                  "--jobs", "1", "-o", str(prof), "--force"])  # 12 episodes fit nothing: --force writes it anyway
    assert r.exit_code == 0, r.output
    meta = yaml.safe_load(prof.read_text())["meta"]
    assert meta["tuned_on"] == {"corpus": str(m), "split": "tune", "worlds": ["s1/house_000"]}
    bench = ["benchmark", "--corpus", str(m), "--profile", str(prof), "--planner", "utility", "--seeds", "1",
             "--starts", "home", "--jobs", "1", "--overwrite"]
    r = run(cli, bench + ["--split", "tune", "-o", str(tmp_path / "b1")])
    assert r.exit_code == 1 and "meta.tuned_on: the profile was tuned on 1 of the worlds" in r.output
    assert not (tmp_path / "b1" / "summary.md").exists()
    r = run(cli, bench + ["--split", "tune", "--allow-tuned", "-o", str(tmp_path / "b2")])
    assert r.exit_code == 0, r.output
    md = (tmp_path / "b2" / "summary.md").read_text()
    head = md.split("## ")[0]
    assert "**Not held out:**" in head and "s1/house_000" in head and "tuning split" in head
    r = run(cli, bench + ["-o", str(tmp_path / "b3")])  # --split test by default: held out, no refusal
    assert r.exit_code == 0, r.output
    head = (tmp_path / "b3" / "summary.md").read_text().split("## ")[0]
    assert "split **test**" in head and "Not held out" not in head


def test_two_series_with_a_start_give_distinct_keys_and_the_counts_asked_for(tmp_path):
    c = load_corpus(_manifest(tmp_path, {"tune": [{"generate": {"seed": 1, "count": 2}},
                                                  {"generate": {"seed": 2, "count": 2, "start": 3}}]}))
    keys = [w.key for w in c.worlds("tune")]
    assert keys == ["s1/house_000", "s1/house_001", "s2/house_003", "s2/house_004"]
    assert [(w.seed, w.index) for w in c.worlds("tune")] == [(1, 0), (1, 1), (2, 3), (2, 4)]
    assert [w.key for w in c.worlds("tune", houses=1)] == ["s1/house_000", "s2/house_003"]
