"""The command line as a user reads it: every argument explained, no repeated choices,
a version, and help that points only at what the repository has."""

from __future__ import annotations

import argparse

import pytest

from deepdispatch import __version__
from deepdispatch.cli import build_parser, main


def _subcommands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    (sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return dict(sub.choices)


def test_version(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["--version"])
    assert exit_.value.code == 0
    assert capsys.readouterr().out.strip() == f"deepdispatch {__version__}"


def test_every_argument_has_help_and_no_choice_is_repeated():
    subs = _subcommands(build_parser())
    assert set(subs) == {"replay", "baseline", "solve", "train", "rollout", "scenarios", "online",
                         "evaluate"}
    for name, parser in subs.items():
        for action in parser._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            assert action.help, f"deepdispatch {name}: {action.dest} has no help"
            if action.choices is not None:
                choices = list(action.choices)
                assert len(choices) == len(set(choices)), \
                    f"deepdispatch {name} {action.dest}: {choices}"


def test_help_names_no_document_outside_the_repository():
    texts = [build_parser().format_help()] + [p.format_help()
                                              for p in _subcommands(build_parser()).values()]
    for text in texts:
        assert "SPEC" not in text, text


def test_scenarios_draws_the_stage_s_days_and_online_reads_them(tmp_path, capsys):
    import json

    import numpy as np

    from deepdispatch.instance import load_instance
    from deepdispatch.stochastic.scenario_files import read_scenarios
    from deepdispatch.stochastic.scenarios import DemandModel, possible_test_days
    from deepdispatch.synthetic import synthetic_instance_dict

    path = tmp_path / "inst.json"
    path.write_text(json.dumps(synthetic_instance_dict(3, 4, seed=2)))
    inst = load_instance(path)
    out = tmp_path / "days.csv"
    assert main(["scenarios", str(path), "--days", "4", "--seed", "7", "--out", str(out)]) == 0
    assert "4 test day(s)" in capsys.readouterr().out
    got = read_scenarios(out, inst)
    np.testing.assert_array_equal(got.demand, possible_test_days(inst, DemandModel(), 7, 4))
    # a later part of the stream is the same days, and the training stream is another
    later = tmp_path / "later.csv"
    assert main(["scenarios", str(path), "--days", "2", "--first", "2", "--seed", "7",
                 "--out", str(later)]) == 0
    np.testing.assert_array_equal(read_scenarios(later, inst).demand, got.demand[2:])
    train = tmp_path / "train.csv"
    nb = ["--distribution", "negative_binomial", "--dispersion", "2"]
    assert main(["scenarios", str(path), "--days", "4", "--seed", "7", "--stream", "train", *nb,
                 "--out", str(train)]) == 0
    assert not np.array_equal(read_scenarios(train, inst).demand, got.demand)
    assert main(["scenarios", str(path), "--days", "0", "--out", str(out)]) == 2
    plans = tmp_path / "plans.csv"
    assert main(["online", "greedy", str(path), str(out), "--out", str(plans)]) == 0
    assert "greedy: 4 days" in capsys.readouterr().out
