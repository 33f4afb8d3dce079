"""The base of every error that is the user's to fix (a bad input, an unusable output
location): the CLI prints its message on one line and exits with code 2.  Anything
else that escapes a command is a bug (README, "When things go wrong").

A library error names the field at fault (`contact.damping`), or the ROLE of the input
at fault ("scenario file", "database", ...: one of ROLES), never a command-line flag:
the library is also called from Python (HilSim, run_sweep, make_report), where there
are no flags.  The CLI names the flag that gives each role (docksim_drake.cli.main
ROLE_FLAGS; docs/architecture.md §7)."""

import typing

# The roles an input plays, as library errors name them.
ROLES = frozenset({
    "scenario file",  # The YAML file of named scenarios.
    "scenario name",  # The entry of that file.
    "override",  # A PATH=VALUE override of a scenario field.
    "rig file",  # A rig specification (the report's requirements check).
    "safety factor",
    "samples per contact",
    "accuracy fraction",
    "workers",  # Local worker processes of a sweep.
    "dask scheduler",  # The dask.distributed scheduler's address.
    "database",  # A sweep's or rig design's SQLite file.
    "output folder",  # The folder a command writes into.
    "output file",  # The file a command writes (bench's JSON).
    "run folder",  # A run folder that is read (a report of it).
    "reference",  # The numerical reference run folder of a HIL run.
    "force",  # Replacing the run already in the output folder.
})


class UserError(Exception):
    """A bad input or output location; the message names the field or the role.

    `subject`: what the message starts with (a field path, a role, a folder; None when
    the message is free text); `detail`: the message after it; `role`: the role of the
    input at fault (one of ROLES, or None); `mentions`: other roles the detail names,
    each written in backticks (`force`).  `text(names)` is the message with the roles
    called by `names` (role → name, e.g. the CLI's flags)."""

    def __init__(self, *args, subject: typing.Optional[str] = None, role: typing.Optional[str] = None,
                 mentions: typing.Iterable[str] = ()):
        if subject is not None and len(args) == 1:
            super().__init__(f"{subject}: {args[0]}" if subject else args[0])
            self.detail = args[0]
        else:
            super().__init__(*args)
            self.detail = str(args[0]) if args else ""
        self.subject = subject or None
        self.role = subject if role is None and subject in ROLES else role
        self.mentions = tuple(mentions)

    def text(self, names: typing.Mapping[str, str]) -> str:
        """The message, the roles in it called by `names` (a role absent from `names`
        stays as the library writes it)."""
        if self.subject is None:
            text = str(self)
        else:
            subject = names.get(self.role, self.subject) if self.subject == self.role else self.subject
            text = f"{subject}: {self.detail}"
        for m in self.mentions:
            if m in names:
                text = text.replace(f"`{m}`", names[m])
        return text
