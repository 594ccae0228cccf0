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
    assert set(subs) == {"replay", "baseline", "solve", "train", "rollout", "online"}
    for name, parser in subs.items():
        for action in parser._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            assert action.help, f"deepdispatch {name}: {action.dest} has no help"
            if action.choices is not None:
                choices = list(action.choices)
                assert len(choices) == len(set(choices)), f"deepdispatch {name} {action.dest}: {choices}"


def test_help_names_no_document_outside_the_repository():
    texts = [build_parser().format_help()] + [p.format_help() for p in _subcommands(build_parser()).values()]
    for text in texts:
        assert "SPEC" not in text, text
