"""What a `hil` command's exit code means, and the two kinds of error behind codes 2 and 3."""

from __future__ import annotations

PASSED = 0  # the run (suite, campaign) met every pass criterion
FAILED = 1  # it ran to the end and a criterion failed, or the system under test died or diverged
BAD_INPUT = 2  # a file, field or option cannot be used: one line names it; nothing ran
INTERNAL_ERROR = 3  # the bench itself could not finish: one line, the traceback in a file named there
INTERRUPTED = 130  # Ctrl-C (SIGINT); 143 for SIGTERM: the log is finished with what was recorded
TERMINATED = 143


class BadInputError(Exception):
    """Input the bench cannot use; the message names the file and the field or option."""


class BenchError(Exception):
    """The bench could not finish its work: a helper process died, the bus went away, a build failed."""
