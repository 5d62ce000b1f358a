"""The one error hierarchy: bad input (exit 2), failed stages (exit 1) and no route (exit 3). Plain exceptions:
the library raises them, the CLI (``cli.main``) maps each to its exit code and one line."""


class G2GError(Exception):
    """Base class: its message is what the operator reads (``str(exc)``)."""

    exit_code = 1


class VenueError(G2GError):
    """Bad input the operator must fix: names the file, the field and the value."""

    exit_code = 2


class BuildError(G2GError):
    """A stage failed for a reason that is not the input's fault."""

    exit_code = 1


class NoRoute(G2GError):
    """``route`` found no route (an answer, not a failure): says why, as the kiosk does."""

    exit_code = 3
