"""The value types of the benchmark programs' options: a count below its
minimum, a time that is not a positive number, is refused by argparse
naming the option (usage, one error line, exit 2) before anything runs or
is written, as a badly formed number is."""

import argparse

from hjb_drake.loading import ScenarioError, check_count, check_positive


def whole_number(minimum: int):
    """An argparse ``type``: a whole number >= `minimum`."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"must be a whole number >= {minimum}, got {text!r}"
            ) from None
        try:
            check_count(value, "value", minimum)
        except ScenarioError:
            raise argparse.ArgumentTypeError(
                f"must be a whole number >= {minimum}, got {text}"
            ) from None
        return value

    parse.__name__ = f"whole number >= {minimum}"
    return parse


def positive_number(text: str) -> float:
    """An argparse ``type``: a positive finite number."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"must be a positive number, got {text!r}"
        ) from None
    try:
        check_positive(value, "value")
    except ScenarioError:
        raise argparse.ArgumentTypeError(
            f"must be a positive number, got {text}"
        ) from None
    return value


# The counts every program takes.
at_least_one = whole_number(1)
seed_number = whole_number(0)
