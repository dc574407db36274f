"""Keys and tokens may begin with '-': the CLI takes them as values of their option, and
every other argument as argparse would."""

from __future__ import annotations

import pytest

from plansidecar.service.cli import SECRET_VALUED, attach_secret_values, build_parser

DASHED_KEY = "-9L$cN]zRazd^l/@0kdS8z%e{]XlQa2iNXanth1F"


@pytest.mark.parametrize("option", SECRET_VALUED)
def test_a_value_that_begins_with_a_dash_stays_the_options_value(option: str) -> None:
    command = "serve" if option in ("--api-token", "--curve-secret-key") else "ping"
    args = build_parser().parse_args(attach_secret_values([command, option, DASHED_KEY, "--port", "7"]))
    assert getattr(args, option[2:].replace("-", "_")) == DASHED_KEY and args.port == 7


def test_other_arguments_pass_through_unchanged() -> None:
    argv = ["ping", "--token=-x", "--port", "7", "--", "--token", "-y"]
    assert attach_secret_values(argv) == argv


def test_a_secret_option_with_no_value_is_still_refused(capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        build_parser().parse_args(attach_secret_values(["ping", "--curve-server-key"]))
    assert exc.value.code == 2 and "expected one argument" in capsys.readouterr().err
