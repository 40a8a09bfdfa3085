"""The command group: every verb is found in its module, and ``main`` turns errors into one line."""

import click
import pytest
from click.testing import CliRunner

from intellimove import cli
from intellimove.core.errors import GoalNotFound


def test_every_verb_is_the_command_of_its_name():
    ctx = click.Context(cli.app)
    assert cli.app.list_commands(ctx) == sorted(cli.VERBS)
    for verb in cli.VERBS:
        command = cli.app.get_command(ctx, verb)
        assert isinstance(command, click.Command) and command.name == verb, verb
    assert cli.app.get_command(ctx, "nosuchverb") is None


@pytest.mark.parametrize("verb", sorted(cli.VERBS))
def test_every_verb_has_help(verb):
    result = CliRunner().invoke(cli.app, [verb, "--help"])
    assert result.exit_code == 0, result.output
    assert result.output.startswith(f"Usage: app {verb} [OPTIONS]")


def _exit_of_main(monkeypatch, error: Exception) -> int:
    def app(**_):
        raise error

    monkeypatch.setattr(cli, "app", app)
    monkeypatch.delenv("INTELLIMOVE_DEBUG", raising=False)
    with pytest.raises(SystemExit) as exited:
        cli.main()
    return exited.value.code


def test_library_errors_are_one_line_and_exit_2(monkeypatch, capsys):
    assert _exit_of_main(monkeypatch, GoalNotFound("goal 'x': nothing")) == 2
    assert capsys.readouterr().err == "intellimove: error: goal 'x': nothing\n"


def test_bugs_are_one_line_and_exit_1(monkeypatch, capsys):
    assert _exit_of_main(monkeypatch, RuntimeError("boom")) == 1
    assert capsys.readouterr().err == ("intellimove: internal error: RuntimeError: boom "
                                       "(set INTELLIMOVE_DEBUG=1 for the traceback and please report it)\n")
