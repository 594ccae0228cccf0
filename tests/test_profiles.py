"""The hyperparameters' one definition: the profiles, the config schema, config/README.md
and the run records all come from the dataclasses of deepdispatch.agents.profiles."""

from __future__ import annotations

import copy
import dataclasses
import json

import pytest
import yaml

from deepdispatch.agents.profiles import (
    DEFAULT_TRAIN,
    HYPER_CLASSES,
    PROFILES,
    MAHyper,
    SAHyper,
    hyper_from_dict,
    hyper_schema,
    hyperparameter_markdown,
    profiles_schema,
    resolve_hyper,
    with_overrides,
)
from deepdispatch.config import ConfigError, config_schema, deep_merge, validate_config
from tests.conftest import REPO


@pytest.fixture(scope="module")
def default() -> dict:
    return yaml.safe_load((REPO / "config/config.yaml").read_text())


def test_every_profile_defines_every_key_of_its_method():
    for profile, methods in PROFILES.items():
        assert set(methods) == set(HYPER_CLASSES), profile
        for method, hyper in methods.items():
            assert type(hyper) is HYPER_CLASSES[method] and hyper.method == method
            names = [f.name for f in dataclasses.fields(hyper)]
            assert names == list(hyper_schema(type(hyper))["properties"])


def test_methods_have_their_own_keys():
    ma = {f.name for f in dataclasses.fields(MAHyper)}
    sa = {f.name for f in dataclasses.fields(SAHyper)}
    assert sa < ma
    assert ma - sa == {"obs_extra", "transitions", "team_spirit", "team_spirit_start",
                       "team_spirit_fraction"}
    assert "difference_rewards" not in ma  # removed: no profile used it (docs/dqn.md)


def test_config_schema_of_profiles_is_generated(default):
    train = config_schema()["properties"]["train"]
    assert train["properties"]["profiles"] == profiles_schema()
    per_method = train["properties"]["profiles"]["additionalProperties"]["properties"]
    for method, cls in HYPER_CLASSES.items():
        assert set(per_method[method]["properties"]) == {f.name for f in dataclasses.fields(cls)}


def test_config_names_a_profile_and_carries_only_overrides(default):
    """config/config.yaml's train section is the package's DEFAULT_TRAIN: the profile's
    name and no override, so the pipeline trains exactly the package's profiles."""
    assert default["train"] == DEFAULT_TRAIN
    assert default["train"]["profiles"] == {}
    for method in HYPER_CLASSES:
        assert resolve_hyper(default["train"], method) \
            == PROFILES[default["train"]["profile"]][method]


def test_config_readme_holds_the_generated_table():
    text = (REPO / "config/README.md").read_text()
    start, end = "<!-- hyperparameters:start -->\n", "<!-- hyperparameters:end -->"
    assert start in text and end in text
    block = text[text.index(start) + len(start):text.index(end)]
    assert block == hyperparameter_markdown(), "run: python scripts/update_docs.py"


def test_markdown_table_shows_each_profile_s_values():
    table = hyperparameter_markdown()
    row = next(line for line in table.splitlines() if line.startswith("| `team_spirit` |"))
    assert row.endswith("| 0 | – | 1 | – |")  # paper MA, (no SA key), improved MA, (no SA key)
    row = next(line for line in table.splitlines() if line.startswith("| `net_arch` |"))
    assert row.endswith("| [256] | [128, 128, 128] | [256] | [128, 128, 128] |")


@pytest.mark.parametrize(("override", "pattern"), [
    ({"improved": {"sa_dqn": {"team_spirit": 0.5}}},
     r"train.profiles.improved.sa_dqn'.*unknown key.*team_spirit.*hyperparameter of ma_dqn only"),
    ({"improved": {"ma_dqn": {"difference_rewards": True}}}, r"unknown key.*difference_rewards"),
    ({"improved": {"ma_dqn": {"gamma": 1.5}}}, r"train.profiles.improved.ma_dqn.gamma"),
    ({"improved": {"ma_dqn": {"net_arch": []}}}, r"train.profiles.improved.ma_dqn.net_arch"),
    ({"own": {"ma_dqn": {"gamma": 0.5}}}, r"train.profiles.own.base.*needs a base"),
    ({"own": {"base": "mine"}}, r"train.profiles.own.base"),
    ({"paper": {"base": "improved"}}, r"paper.*is a package profile"),
    ({"improved": {"ma_dqn": {"transitions": "aircraft", "n_steps": 3, "gamma": 0.9}}},
     r"need gamma = 1"),
    ({"improved": {"sa_dqn": {"demo_searches": 0}}},
     r"demo_search_evals = 30000 needs demo_searches"),
])
def test_bad_profiles_are_refused_by_name(default, override, pattern):
    bad = deep_merge(copy.deepcopy(default), {"train": {"profiles": override}})
    with pytest.raises(ConfigError, match=pattern):
        validate_config(bad, source="bad.yaml")


def test_unknown_profile_is_refused(default):
    bad = deep_merge(copy.deepcopy(default), {"train": {"profile": "fancy"}})
    with pytest.raises(ConfigError, match=r"unknown training profile 'fancy'"):
        validate_config(bad, source="bad.yaml")


def test_overrides_and_new_profiles(default):
    train = deep_merge(default["train"], {"profiles": {
        "improved": {"ma_dqn": {"episodes": 10, "net_arch": [64, 64]}},
        "own": {"base": "improved", "ma_dqn": {"team_spirit": 0.0}},
    }})
    validate_config(deep_merge(copy.deepcopy(default), {"train": train}))
    h = resolve_hyper(train, "ma_dqn")
    assert h.episodes == 10 and h.net_arch == (64, 64) and h.reward == "dollar"
    assert resolve_hyper(train, "sa_dqn") == PROFILES["improved"]["sa_dqn"]
    own = resolve_hyper(train, "ma_dqn", "own")
    assert own == dataclasses.replace(PROFILES["improved"]["ma_dqn"], team_spirit=0.0)
    assert resolve_hyper(train, "ma_dqn", "paper") == PROFILES["paper"]["ma_dqn"]


def test_with_overrides_names_the_key():
    with pytest.raises(ValueError,
                       match=r"here: unknown sa_dqn hyperparameter.*obs_extra.*ma_dqn only"):
        with_overrides(PROFILES["paper"]["sa_dqn"], {"obs_extra": True}, where="here")
    with pytest.raises(ValueError, match=r"'learning_rate'"):
        with_overrides(PROFILES["paper"]["sa_dqn"], {"learning_rate": 0})


def test_run_record_round_trips(tmp_path):
    """hyperparameters.json holds every field; reading it back gives the same object."""
    for method, hyper in PROFILES["improved"].items():
        record = {"profile": "improved", "method": method, **dataclasses.asdict(hyper), "seed": 0}
        path = tmp_path / f"{method}.json"
        path.write_text(json.dumps(record))
        assert hyper_from_dict(method, json.loads(path.read_text())) == hyper
    record.pop("n_steps")
    with pytest.raises(ValueError, match=r"sa_dqn.*\['n_steps'\] missing"):
        hyper_from_dict("sa_dqn", record, source="x.json")
