"""The docs test's report: where its time went."""

import docs_blocks


def pytest_terminal_summary(terminalreporter):
    seconds = docs_blocks.SECONDS
    if not seconds:
        return
    terminalreporter.write_sep("-", "documented commands, slowest first")
    terminalreporter.write_line(
        f"{len(seconds)} commands, {sum(seconds.values()):.0f} s summed over "
        "the parallel runs"
    )
    for command, took in sorted(seconds.items(), key=lambda x: -x[1])[:8]:
        terminalreporter.write_line(f"{took:6.1f} s  {command}")
