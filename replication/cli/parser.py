"""The command line's grammar, drawn from the typed commands (:data:`COMMANDS`): each command's
options dataclass (:mod:`replication.common.options`) becomes its subparser, one option per field,
its flag, help and default from the field; nothing here decides what a command does."""

from __future__ import annotations

import argparse
import dataclasses
import typing
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from replication.common.options import Command
from replication.experiments import commands as training
from replication.experiments.profiles import parse_override
from replication.publish import commands as publishing

COMMANDS: tuple[Command, ...] = (*training.COMMANDS, *publishing.COMMANDS)
"""Every ``replicate`` command, in the order ``replicate --help`` lists them."""


class SetOverride(argparse.Action):
    """``--set FIELD=VALUE``, read where the command line is: each one into the namespace's dict of
    typed overrides (:func:`~replication.experiments.profiles.parse_override`), the later of two for one
    field winning; text that names no field is refused at once."""

    def __call__(
        self,
        parser: argparse.ArgumentParser,
        namespace: argparse.Namespace,
        values: str | Sequence[Any] | None,
        option_string: str | None = None,
    ) -> None:
        try:
            key, value = parse_override(str(values))
        except ValueError as err:
            parser.error(str(err))
        setattr(namespace, self.dest, {**getattr(namespace, self.dest, {}), key: value})


def _kind(annotation: Any) -> dict[str, Any]:
    """How argparse reads a field of this type: a switch, a converted value, one or more, or --set."""
    if annotation is bool:
        return {"action": "store_true"}
    if typing.get_origin(annotation) is Mapping:
        return {"action": SetOverride}
    arguments = [a for a in typing.get_args(annotation) if a is not type(None)]
    if typing.get_origin(annotation) is tuple:
        return {"nargs": "+", **_kind(arguments[0])}
    if arguments:  # X | None
        return _kind(arguments[0])
    return {"type": annotation} if annotation in (int, Path) else {}


def _fields(options: type) -> list[dataclasses.Field[Any]]:
    """The options' fields, the command's own first, then those of each base it takes them from."""
    declared = {f.name: next(i for i, c in enumerate(options.__mro__) if f.name in vars(c).get("__annotations__", {}))
                for f in dataclasses.fields(options)}  # fmt: skip
    return sorted(dataclasses.fields(options), key=lambda f: declared[f.name])


def _add(parser: argparse.ArgumentParser, command: Command) -> None:
    """``command``'s subparser: one option per field of its options, its handler as ``typed``."""
    hints = typing.get_type_hints(command.options)
    groups: dict[str, Any] = {}
    for field in _fields(command.options):
        meta = field.metadata
        kind = _kind(hints[field.name])
        if meta["const"] is not None:
            kind = {"nargs": "?", "const": meta["const"]}
        where: Any = parser
        if meta["exclusive"] and meta["exclusive"] not in groups:
            groups[meta["exclusive"]] = parser.add_mutually_exclusive_group(required=meta["required"])
        if meta["exclusive"]:
            where = groups[meta["exclusive"]]
        named = {k: meta[k] for k in ("metavar", "choices") if meta[k] is not None and "action" not in kind}
        if kind.get("action") is SetOverride:
            named["metavar"] = meta["metavar"]
        required = field.default is dataclasses.MISSING and field.default_factory is dataclasses.MISSING
        where.add_argument(
            meta["flag"] or "--" + field.name.replace("_", "-"),
            dest=field.name,
            default=argparse.SUPPRESS,
            help=meta["help"],
            **({"required": True} if required else {}),
            **kind,
            **named,
        )
    parser.set_defaults(typed=command)


def _version() -> str:
    from importlib import metadata

    try:
        return metadata.version("atrtd3-replication")
    except metadata.PackageNotFoundError:  # run from a checkout that is not installed
        return "unknown (not installed)"


def build_parser() -> argparse.ArgumentParser:
    """The ``replicate`` parser: every command of :data:`~replication.cli.parser.COMMANDS`."""
    parser = argparse.ArgumentParser(
        prog="replicate", description="Train and regenerate the ATRTD3 replication's artefacts."
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    commands = parser.add_subparsers(dest="command", required=True)
    for command in COMMANDS:
        _add(commands.add_parser(command.name, help=command.help, description=command.description), command)
    return parser


def parse(parser: argparse.ArgumentParser, argv: Sequence[str]) -> tuple[Command, dict[str, Any]]:
    """The command ``argv`` names and the options it gives (lists as tuples; the others keep their
    defaults when the options are built)."""
    args = vars(parser.parse_args(list(argv)))
    command: Command = args.pop("typed")
    args.pop("command")
    return command, {k: tuple(v) if isinstance(v, list) else v for k, v in args.items()}
