"""The value types of the benchmark programs' options: a count below its
minimum, a time that is not a positive number, is refused by argparse
naming the option (usage, one error line, exit 2) before anything runs or
is written, as a badly formed number is."""

import argparse
import shlex
import sys

from hjb_drake.loading import ScenarioError, check_count, check_positive


def _option_type(convert, check, wording: str):
    """An argparse ``type``: `convert` the text, then `check` the value (a
    loading check, raising ScenarioError); either failing is `wording`."""

    def parse(text: str):
        try:
            value = convert(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{wording}, got {text!r}") from None
        try:
            check(value, "value")
        except ScenarioError:
            raise argparse.ArgumentTypeError(f"{wording}, got {text}") from None
        return value

    return parse


def whole_number(minimum: int):
    """An argparse ``type``: a whole number >= `minimum`."""
    return _option_type(
        int,
        lambda value, path: check_count(value, path, minimum),
        f"must be a whole number >= {minimum}",
    )


# A positive finite number.
positive_number = _option_type(float, check_positive, "must be a positive number")
# The counts every program takes.
at_least_one = whole_number(1)
seed_number = whole_number(0)


def invocation(argv: list[str]) -> str:
    """The command line that ran a benchmark, for its page: the program
    (``hjb-drake benchmark NAME``, or ``python SCRIPT``) and `argv`,
    quoted as a shell would need."""
    program = sys.argv[0] if sys.argv and sys.argv[0] else "python -m hjb_drake"
    if program.endswith(".py"):
        program = f"python {program}"
    return " ".join([program, *map(shlex.quote, argv)])
