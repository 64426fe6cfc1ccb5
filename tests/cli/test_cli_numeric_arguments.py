"""Every numeric option of every sub-command refuses an out-of-range value as the parser's one-line error."""

import argparse

import pytest

from sb3_prmorl import cli

#: A value each numeric argument type refuses, one it takes, and the name its error gives.
OUT_OF_RANGE = {
    cli.positive_int: ("0", "3", "positive int"),
    cli.at_least_two: ("1", "2", "int >= 2"),
    cli.non_negative_int: ("-1", "0", "non-negative int"),
    cli.positive_float: ("0", "1e-4", "positive float"),
    cli.non_negative_float: ("-0.5", "0", "non-negative float"),
    cli.unit_float: ("1.5", "1", "float in [0, 1]"),
}


def numeric_options() -> list[tuple[str, str, object]]:
    """(sub-command, option, type) of every option that takes a number."""
    parser = cli.build_parser()
    commands = next(action for action in parser._actions if isinstance(action, argparse._SubParsersAction))
    options = [
        (name, action.option_strings[0], action.type)
        for name, sub in commands.choices.items()
        for action in sub._actions
        if action.option_strings and action.type in OUT_OF_RANGE
    ]
    # Those the users met, and the ones the issue lists, are among them.
    for name, flag in [("train", "--steps"), ("train", "--bc-weight"), ("train", "--batch-size"),
                       ("evaluate", "--episodes"), ("evaluate", "--max-steps"), ("adapt", "--divisions"),
                       ("adapt", "--threads"), ("collect", "--n-trajectories")]:  # fmt: skip
        assert any(option[:2] == (name, flag) for option in options), (name, flag)
    return options


@pytest.mark.parametrize(("command", "flag", "kind"), numeric_options())
def test_out_of_range_is_one_line(command, flag, kind, capsys):
    bad, good, name = OUT_OF_RANGE[kind]
    positional = {"evaluate": ["model.zip"], "adapt": ["model.zip"], "collect": ["--pgmorl", "p", "--output", "d.h5"]}
    args = [command, *positional.get(command, [])]
    with pytest.raises(SystemExit) as exit_info:
        cli.build_parser().parse_args([*args, flag, bad])
    assert exit_info.value.code == 2
    assert capsys.readouterr().err == f"sb3-prmorl {command}: error: argument {flag}: invalid {name} value: '{bad}'\n"
    assert cli.build_parser().parse_args([*args, flag, good]) is not None


@pytest.mark.parametrize("text", ["abc", "nan", "inf", "1.5"])
def test_not_a_number_is_refused(text):
    with pytest.raises(argparse.ArgumentTypeError, match=f"invalid positive int value: '{text}'"):
        cli.positive_int(text)
