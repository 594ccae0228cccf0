"""Config validation: the defaults are valid and every bad config fails clearly."""

from __future__ import annotations

import copy
import re
from pathlib import Path

import pytest
import yaml

from deepdispatch.config import (
    ConfigError,
    cases,
    config_schema,
    deep_merge,
    load_config,
    validate_config,
)
from tests.conftest import REPO, run_snakemake


@pytest.fixture(scope="module")
def default() -> dict:
    return yaml.safe_load((REPO / "config/config.yaml").read_text())


def test_default_config_is_valid_and_has_36_cases(default):
    validate_config(copy.deepcopy(default))
    ids = [c.id for c in cases(default)]
    assert len(ids) == 36 and len(set(ids)) == 36
    assert ids[0] == "M3_N5_HDB" and "M4_N5_HDB" in ids


def test_test_config_merges_and_is_small():
    cfg = load_config(REPO / "config/config.yaml", REPO / "config/test.yaml")
    assert 1 <= len(cases(cfg)) <= 2


def test_schema_sections_match_default_sections(default):
    """The defaults file and the schema stay in sync: same sections, every key known."""
    assert set(config_schema()["properties"]) == set(default)


def _leaf_keys(schema: dict, prefix: str = "") -> list[str]:
    out = []
    for k, sub in schema.get("properties", {}).items():
        path = f"{prefix}.{k}" if prefix else k
        out.append(path)
        if isinstance(sub, dict) and sub.get("type") == "object":
            out += _leaf_keys(sub, path)
    return out


def test_config_readme_documents_every_key():
    doc = (REPO / "config/README.md").read_text()
    # every section has a heading; every key down to depth 3 appears in backticks, alone
    # or as the prefix of a documented sub-key (`demand.flows.source` documents demand.flows)
    keys = [k for k in _leaf_keys(config_schema()) if k.count(".") <= 2]
    missing = [k for k in keys if "." in k and f"`{k}" not in doc]
    missing += [k for k in keys if "." not in k and f"\n## {k}\n" not in doc]
    assert not missing, f"config/README.md does not document {missing}"


@pytest.mark.parametrize(
    ("override", "pattern"),
    [
        ({"grid": {"colour": "red"}}, r"key 'grid'.*unknown key.*colour"),
        ({"bogus_section": {}}, r"unknown key.*bogus_section"),
        ({"aircraft": {"capacity": "four"}}, r"key 'aircraft.capacity'.*not of type 'integer'"),
        ({"grid": {"N": [5, 0]}}, r"key 'grid.N\[1\]'.*0 is less than the minimum of 1"),
        ({"grid": {"M": [3, 6]}}, r"key 'grid.M\[1\]'.*6 is greater than the maximum of 5"),
        ({"grid": {"M": [1]}}, r"key 'grid.M\[0\]'.*less than the minimum of 2"),
        ({"grid": {"blocks": ["HDB", "XDB"]}},
         r"key 'grid.blocks\[1\]'.*'XDB' is not defined.*HDB"),
        ({"episode": {"blocks": {"HDB": "25:00"}}}, r"key 'episode.blocks.HDB'"),
        ({"run": {"seeds": []}}, r"key 'run.seeds'"),
        ({"scale": {"cases": ["M13_N50_DAY"]}},
         r"key 'scale.cases\[0\]': 'M13_N50_DAY': M = 13, but the scale network has 12 vertiports"),
        ({"scale": {"cases": ["M5_N50_HDB"]}}, r"key 'scale.cases\[0\]'.*does not match"),
        ({"network": {"pads": 1}},
         r"key 'network.pads': case 'M3_N5_HDB': pads \[1, 1, 1\] of its 3 "
         r"vertiports cannot hold N = 5"),
        ({"scale": {"vertiports": [{"icao": "KOAK", "county_fips": "06001"}]}},
         r"key 'scale.vertiports': \['KOAK'\] already in the network"),
        ({"episode": {"blocks": {"DAY": "06:00"}}},
         r"key 'episode.blocks': 'DAY' is the scale grid's block"),
    ],
)
def test_bad_config_names_the_key(default, override, pattern):
    bad = deep_merge(copy.deepcopy(default), override)
    with pytest.raises(ConfigError, match=pattern):
        validate_config(bad, source="bad.yaml")


def test_a_vertiport_s_own_pads_override_the_rule(default):
    from deepdispatch.config import Case, case_pads, check_pads

    cfg = copy.deepcopy(default)
    cfg["network"]["vertiports"][1]["pads"] = 1
    assert case_pads(cfg, Case(3, 10, "HDB")) == [5, 1, 5]  # ceil(10 / 2) where not set
    validate_config(cfg)  # [ceil(N / 2), 1, ceil(N / 2)] holds every N of the grid
    cfg["network"]["pads"] = 10
    assert case_pads(cfg, Case(4, 20, "MDB")) == [10, 1, 10, 10]
    validate_config(cfg)
    cfg["network"]["vertiports"][1]["pads"] = 0
    with pytest.raises(ConfigError, match=r"key 'network.vertiports\[1\].pads': "
                                          r"0 is less than the minimum of 1"):
        validate_config(cfg)
    cfg["network"]["vertiports"][1]["pads"] = 1
    cfg["network"]["pads"] = 2
    with pytest.raises(ConfigError,
                       match=r"case 'M3_N10_HDB': pads \[2, 1, 2\].*own: \{'KHAF': 1\}.*N = 10"):
        check_pads(cfg, Case(3, 10, "HDB"))


def test_a_conflict_only_the_scale_stage_has_is_its_own_error(default):
    """network.pads = 10 holds every case of the default grid; the scale grid's M8_N100
    cannot hold its fleet: the config is valid, and the scale case's pads say why."""
    from deepdispatch.config import check_pads, scale_cases

    cfg = deep_merge(copy.deepcopy(default), {"network": {"pads": 10}})
    assert "M8_N100_DAY" in {c.id for c in scale_cases(cfg)}
    validate_config(cfg)
    big = next(c for c in scale_cases(cfg) if c.id == "M8_N100_DAY")
    with pytest.raises(ConfigError,
                       match=r"key 'scale.cases': case 'M8_N100_DAY': pads \[10(, 10){7}\] "
                             r"of its 8 vertiports cannot hold N = 100"):
        check_pads(cfg, big)


def test_workflow_plans_the_default_run_and_refuses_the_scale_stage_with_too_few_pads(tmp_path):
    (tmp_path / "pads.yaml").write_text(yaml.safe_dump({"network": {"pads": 10}}))
    extra = ["--configfile", str(tmp_path / "pads.yaml")]
    ok = run_snakemake(["-n", *extra], tmp_path, timeout=300)
    assert ok.returncode == 0, (ok.stdout + ok.stderr)[-2000:]
    bad = run_snakemake(["-n", "scale", *extra], tmp_path, timeout=300)
    assert bad.returncode != 0
    assert "key 'scale.cases': case 'M8_N100_DAY'" in bad.stdout + bad.stderr, \
        (bad.stdout + bad.stderr)[-2000:]


def test_M_beyond_listed_vertiports(default):
    bad = copy.deepcopy(default)
    bad["network"]["vertiports"] = bad["network"]["vertiports"][:3]
    with pytest.raises(ConfigError, match=r"grid.M\[1\].*4 is outside 2..3"):
        validate_config(bad)


def test_workflow_refuses_bad_config_before_any_rule(tmp_path, default):
    bad = {"grid": {"N": [0]}}
    (tmp_path / "bad.yaml").write_text(yaml.safe_dump(bad))
    res = run_snakemake(["-n", "--configfile", str(tmp_path / "bad.yaml")], tmp_path, timeout=120)
    assert res.returncode != 0
    out = res.stdout + res.stderr
    assert re.search(r"grid\.N\[0\]", out), out[-2000:]
    assert not (tmp_path / "results").exists()


def test_workflow_paths_are_relative_only_from_the_checkout(tmp_path):
    from deepdispatch.provenance import workflow_path

    checkout, elsewhere = tmp_path / "checkout", tmp_path / "work"
    checkout.mkdir()
    elsewhere.mkdir()
    assert workflow_path(checkout, "resources", "x.csv", cwd=checkout) == Path("resources/x.csv")
    assert workflow_path(checkout, "resources", cwd=elsewhere) == checkout.resolve() / "resources"
    assert workflow_path(checkout, "resources", cwd=checkout / ".") == Path("resources")


def test_code_fingerprint_follows_the_imported_library_code_only(tmp_path):
    """The digest covers the modules a script imports, transitively (relative imports and
    imports inside functions included, with their packages), and their code only."""
    from deepdispatch.provenance import code_fingerprint, imported_modules

    pkg = tmp_path / "deepdispatch"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text('"""top."""\n')
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "sub" / "a.py").write_text("from . import b\n\ndef f():\n"
                                      "    from deepdispatch import c\n    return c.X\n")
    (pkg / "sub" / "b.py").write_text("Y = 2\n")
    (pkg / "c.py").write_text("X = 1\n")
    (pkg / "unused.py").write_text("Z = 3\n")
    script = tmp_path / "script.py"
    script.write_text("import json\nfrom deepdispatch.sub.a import f\n")
    mods = imported_modules(script, pkg)
    assert list(mods) == ["deepdispatch", "deepdispatch.c", "deepdispatch.sub",
                          "deepdispatch.sub.a", "deepdispatch.sub.b"]
    before = code_fingerprint(script, pkg)
    (pkg / "unused.py").write_text("Z = 4\n")
    (pkg / "c.py").write_text('"""Docstring."""\n\n# a comment\nX = (\n    1\n)\n')
    assert code_fingerprint(script, pkg) == before
    (pkg / "c.py").write_text("X = 2\n")
    assert code_fingerprint(script, pkg) != before


def test_code_fingerprint_covers_the_templates_a_module_renders(tmp_path):
    """A page template is code of the module that names it (and the templates it includes):
    changing one changes the digest of a script that imports that module, and of no other."""
    from deepdispatch.provenance import code_fingerprint

    pkg = tmp_path / "deepdispatch"
    (pkg / "report" / "templates").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "report" / "__init__.py").write_text("")
    (pkg / "report" / "page.py").write_text('PAGE = "page.rst.j2"\n')
    (pkg / "report" / "other.py").write_text('X = "not a template"\n')
    (pkg / "report" / "templates" / "page.rst.j2").write_text(
        'Title\n{% include "part.rst.j2" %}\n')
    (pkg / "report" / "templates" / "part.rst.j2").write_text("Words.\n")
    (pkg / "report" / "templates" / "unused.rst.j2").write_text("Unused.\n")
    page, other = tmp_path / "page_script.py", tmp_path / "other_script.py"
    page.write_text("from deepdispatch.report import page\n")
    other.write_text("from deepdispatch.report import other\n")
    before = code_fingerprint(page, pkg), code_fingerprint(other, pkg)
    (pkg / "report" / "templates" / "unused.rst.j2").write_text("Changed.\n")
    assert (code_fingerprint(page, pkg), code_fingerprint(other, pkg)) == before
    (pkg / "report" / "templates" / "part.rst.j2").write_text("Other words.\n")
    assert code_fingerprint(page, pkg) != before[0]
    assert code_fingerprint(other, pkg) == before[1]


def test_every_case_profile_puts_the_costly_stochastic_methods_on_every_case():
    """config/every_case.yaml runs mpc_saa and ma_dagger on all 36 cases (null = every case
    of the stage) and changes nothing else; the default runs them on three."""
    from deepdispatch.stochastic.paths import method_cases

    base = load_config(REPO / "config/config.yaml")
    wide = load_config(REPO / "config/config.yaml", REPO / "config/every_case.yaml")
    ids = [c.id for c in cases(base)]
    for m in ("mpc_saa", "ma_dagger"):
        assert method_cases(wide["stochastic"], m, ids) == ids
        assert len(method_cases(base["stochastic"], m, ids)) == 3
        assert method_cases(wide["stochastic"], m, ids[:2]) == ids[:2]
    for section in (base, wide):
        section["stochastic"]["mpc_saa"].pop("cases")
        section["stochastic"]["ma_dagger"].pop("cases")
    assert wide == base
