"""`python -m hil`: the `hil` command."""

import sys

from hil.cli import command

sys.exit(command())
