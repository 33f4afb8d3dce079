"""The base of every error that is the user's to fix (a bad input, an unusable output
location): the CLI prints its message on one line and exits with code 2.  Anything
else that escapes a command is a bug (README, "When things go wrong")."""


class UserError(Exception):
    """A bad input or output location; the message names the field or option."""
