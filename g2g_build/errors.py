"""The one error hierarchy: bad input (exit 2) and failed stages (exit 1)."""

import click


class G2GError(click.ClickException):
    """Base class; click prints ``Error: <message>`` on one line, no traceback."""

    exit_code = 1


class VenueError(G2GError):
    """Bad input the operator must fix: names the file, the field and the value."""

    exit_code = 2


class BuildError(G2GError):
    """A stage failed for a reason that is not the input's fault."""

    exit_code = 1
