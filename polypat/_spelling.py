"""Messages that name an option in the caller's own spelling.

A warning such as "the boundary tiles are left out; boundary='close' keeps them" is raised by the
Python API and printed by the command line, where the same option is ``--boundary close``. Such a
message is a :class:`Message`: a ``str`` in the Python spelling (what a caller of the API sees, in
a result's ``warnings`` list or a logged record) that also carries its command-line text in
:attr:`Message.cli`. The command line prints :func:`cli_text` of every warning it shows; nothing
else changes its wording::

    msg = message("the tiles are left out; {} keeps them", Option("boundary='close'", "--boundary close"))
    str(msg)       # "the tiles are left out; boundary='close' keeps them"
    cli_text(msg)  # "the tiles are left out; --boundary close keeps them"
"""

from __future__ import annotations

import logging

__all__ = ["Option", "Message", "message", "cli_text", "cli_record"]


class Option:
    """An option named in a message: its Python spelling and its command-line spelling."""

    __slots__ = ("api", "cli")

    def __init__(self, api: str, cli: str):
        self.api, self.cli = str(api), str(cli)

    def __repr__(self) -> str:
        return f"Option({self.api!r}, {self.cli!r})"


class Message(str):
    """A message in the Python spelling (``str(msg)``) with its command-line text in :attr:`cli`."""

    cli: str

    def __new__(cls, api: str, cli: str):
        obj = super().__new__(cls, api)
        obj.cli = str(cli)
        return obj

    def __reduce__(self):  # pickled to batch workers and back: keep both spellings
        return (Message, (str(self), self.cli))

    def __add__(self, other):
        return Message(str(self) + str(other), self.cli + cli_text(other))

    def __radd__(self, other):
        return Message(str(other) + str(self), cli_text(other) + self.cli)


def message(template: str, *options: Option | str) -> Message:
    """``template.format(*options)`` in both spellings (a plain str argument is the same in both)."""
    api = template.format(*(o.api if isinstance(o, Option) else o for o in options))
    cli = template.format(*(o.cli if isinstance(o, Option) else cli_text(o) for o in options))
    return Message(api, cli)


def cli_text(text) -> str:
    """The command-line text of a message: :attr:`Message.cli`, or ``str(text)`` for any other value."""
    return text.cli if isinstance(text, Message) else str(text)


def cli_record(record: logging.LogRecord) -> logging.LogRecord:
    """A copy of a log record whose message and arguments are in the command-line spelling."""
    record = logging.makeLogRecord(record.__dict__)
    record.msg = cli_text(record.msg) if isinstance(record.msg, Message) else record.msg
    if isinstance(record.args, tuple):
        record.args = tuple(cli_text(a) if isinstance(a, Message) else a for a in record.args)
    return record
