"""The user-facing pages: docs/rl.md as a user runs it (its Python snippets, then its
shell commands, on an instance file where the page expects one: a synthetic M = 3, N = 5
case, and a shorter training than the page's, the only change), and docs/spec.md as the
reference the code cites."""

from __future__ import annotations

import json
import re
import shlex

import pytest

from deepdispatch.cli import main
from deepdispatch.synthetic import synthetic_instance_dict
from tests.conftest import REPO

PAGE = REPO / "docs/rl.md"
PAGE_STEPS = "total_timesteps=20_000"


def _blocks(lang: str) -> list[str]:
    return re.findall(rf"^```{lang}\n(.*?)^```", PAGE.read_text(), flags=re.M | re.S)


def _money(text: str, label: str) -> float:
    """The dollar figure after ``label`` in ``text`` (``profit $1,234.56``)."""
    return float(re.search(rf"{label}:?\s*\$(-?[\d,]+\.\d+)", text).group(1).replace(",", ""))


def test_the_page_trains_scores_and_plays_as_it_says(tmp_path, monkeypatch, capsys):
    import gymnasium as gym
    from stable_baselines3 import DQN

    from deepdispatch.instance import load_instance
    from deepdispatch.plans import read_placement

    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    case = tmp_path / "results/instances/M3_N5_HDB.json"
    case.parent.mkdir(parents=True)
    case.write_text(json.dumps(synthetic_instance_dict(3, 5, seed=1)))
    python, shell = _blocks("python"), _blocks("bash")
    assert len(python) == 3 and len(shell) == 1
    train, factory, multi = python
    assert PAGE_STEPS in train and len(train.strip().splitlines()) <= 12
    exec(compile(train.replace(PAGE_STEPS, "total_timesteps=1_500"), str(PAGE), "exec"), {})
    assert (tmp_path / "my_dqn.zip").exists()
    (tmp_path / "my_dqn_policy.py").write_text(factory)
    exec(compile(multi, str(PAGE), "exec"), {})

    out = {}
    for line in shell[0].strip().splitlines():
        argv = shlex.split(line)
        assert argv[0] == "deepdispatch"
        capsys.readouterr()
        assert main(argv[1:]) == 0, line
        out.setdefault(argv[1], []).append(capsys.readouterr().out)
    optimum = _money(out["solve"][0], "profit")
    on_case, on_days = out["evaluate"]
    profit = _money(on_case, "profit")
    assert _money(on_case, "optimum") == pytest.approx(optimum, abs=0.005)
    assert profit <= optimum + 0.005  # the optimum bounds every plan
    assert _money(out["replay"][0], "profit") == pytest.approx(profit, abs=0.005)

    # what evaluate scored is the agent's own greedy episode from the optimiser's placement
    inst = load_instance(case)
    env = gym.make("deepdispatch/JointDispatch-v0", instance=inst, reward="dollar",
                   placement=read_placement(tmp_path / "opt.csv", inst))
    model = DQN.load(tmp_path / "my_dqn.zip")
    obs, _ = env.reset(seed=0)
    total, done = 0.0, False
    while not done:
        obs, _, done, _, info = env.step(int(model.predict(obs, deterministic=True)[0]))
        total += info["profit"]
    assert total == pytest.approx(profit, abs=0.005)

    pct = float(re.search(r"([\d.]+)% of hindsight", on_days).group(1))
    assert 0.0 < pct <= 100.0 + 1e-9  # each day's hindsight optimum bounds the agent's day
    assert (tmp_path / "days.csv").exists() and (tmp_path / "my_dqn_days.csv").exists()


@pytest.mark.parametrize("env_id",
                         ["deepdispatch/JointDispatch-v0", "deepdispatch/SequentialDispatch-v0"])
def test_the_page_names_the_registered_ids(env_id):
    import gymnasium as gym

    import deepdispatch.envs  # noqa: F401

    assert env_id in PAGE.read_text() and env_id in gym.registry


def test_every_spec_section_the_code_cites_exists():
    spec = (REPO / "docs/spec.md").read_text()
    headings = set(re.findall(r"^## (\d+a?)\. ", spec, flags=re.M))
    assert {str(n) for n in range(1, 11)} <= headings
    cited: dict[str, str] = {}
    for path in [*(REPO / "src").rglob("*.py"), *(REPO / "workflow").rglob("*.py"),
                 *(REPO / "workflow").rglob("*.smk")]:
        for m in re.finditer(r"(?:SPEC|docs/spec\.md)[ -](?:section |sections )?(\d+a?)",
                             path.read_text()):
            cited.setdefault(m.group(1), str(path.relative_to(REPO)))
    assert {"4", "8", "9"} <= set(cited)
    missing = {n: where for n, where in cited.items() if n not in headings}
    assert not missing, missing


def test_the_spec_points_at_nothing_outside_the_repository():
    spec = (REPO / "docs/spec.md").read_text()
    assert "shared/" not in spec and "../" not in spec
    for path in re.findall(r"`((?:resources|docs|config)/[\w./-]+)`", spec):
        assert (REPO / path).exists(), path
