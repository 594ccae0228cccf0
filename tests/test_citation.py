"""LICENSE and CITATION.cff: present, valid, and consistent with the package metadata."""

from __future__ import annotations

import copy
import hashlib
import json
import tomllib
from pathlib import Path

import jsonschema
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
SCHEMA = ROOT / "tests" / "fixtures" / "citation" / "schema-1.2.0.json"
SCHEMA_SHA256 = "0b8d22140da702d766df318dcff3a91af2f39521298dcf36d76315fd99cc169b"


@pytest.fixture(scope="module")
def validator():
    assert hashlib.sha256(SCHEMA.read_bytes()).hexdigest() == SCHEMA_SHA256
    schema = json.loads(SCHEMA.read_text())
    return jsonschema.Draft7Validator(schema,
                                      format_checker=jsonschema.Draft7Validator.FORMAT_CHECKER)


@pytest.fixture(scope="module")
def cff():
    return yaml.safe_load((ROOT / "CITATION.cff").read_text())


@pytest.fixture(scope="module")
def project():
    return tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]


def test_citation_file_is_valid_cff(validator, cff):
    errors = sorted(validator.iter_errors(cff), key=str)
    assert not errors, "\n".join(f"{list(e.path)}: {e.message}" for e in errors)
    assert cff["cff-version"] == "1.2.0"


def test_the_validator_rejects_a_broken_citation_file(validator, cff):
    broken = copy.deepcopy(cff)
    del broken["authors"]
    assert not validator.is_valid(broken)
    broken = copy.deepcopy(cff)
    broken["references"][0]["identifiers"][1]["type"] = "isbn"
    assert not validator.is_valid(broken)


def test_citation_file_matches_the_package_and_cites_the_study(cff, project):
    assert cff["version"] == project["version"]
    assert cff["license"] == project["license"]["text"] == "MIT"
    study = cff["references"][0]
    ids = {i["type"]: i["value"] for i in study["identifiers"]}
    assert ids == {"other": "arXiv:2312.10809", "doi": "10.48550/arXiv.2312.10809"}
    assert "arXiv:2312.10809" in (ROOT / "README.md").read_text()
    assert [a["family-names"] for a in study["authors"]] \
        == ["Sabziyan Varnousfaderani", "Shihab", "Dulia"]


def test_license_is_the_mit_text(project):
    text = (ROOT / "LICENSE").read_text()
    assert text.startswith("MIT License\n\nCopyright (c) ")
    assert "Permission is hereby granted, free of charge" in text
    assert 'THE SOFTWARE IS PROVIDED "AS IS", WITHOUT WARRANTY OF ANY KIND' in text
    assert project["license"]["text"] == "MIT"
