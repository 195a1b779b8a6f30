"""Typed commands: each ``replicate`` command's options are one frozen dataclass, declared in the layer
that owns the command's work, each field with its help and its default; :func:`option` writes such a
field and :class:`Command` binds the dataclass to the function that runs it. The command line
(:mod:`replication.cli.parser`) draws its parser from them and hands the function the typed options.

The flag is the field's name (``batch_size`` → ``--batch-size``) unless ``flag`` names another; the
annotation says how the command line reads it: ``bool`` a switch, ``int``/``Path`` converted,
``tuple[int, ...]`` one or more, ``Overrides`` ``--set FIELD=VALUE`` any number of times."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Generic, TypeVar

__all__ = ["Command", "Overrides", "option", "positive"]

Overrides = Mapping[str, Any]
"""The type of a ``--set`` field: typed overrides, field → value (the later of two for one field wins)."""

MISSING: Any = dataclasses.MISSING


def option(
    default: Any = MISSING,
    *,
    help: str,
    flag: str = "",
    metavar: str | None = None,
    choices: tuple[str, ...] | None = None,
    exclusive: str = "",
    required: bool = False,
    const: str | None = None,
) -> Any:
    """A field of a command's options: its ``default``, its ``help`` and how the command line takes it
    (``flag``, ``metavar``, ``choices``; ``exclusive``: the name of a group of which at most one is
    given, exactly one where a member is ``required``; ``const``: the value of a bare ``--flag``, which
    then takes an optional value)."""
    metadata = {
        "help": help,
        "flag": flag,
        "metavar": metavar,
        "choices": choices,
        "exclusive": exclusive,
        "required": required,
        "const": const,
    }
    if isinstance(default, list):  # a sequence is a tuple in the options
        items = tuple(default)
        return field(default_factory=lambda: items, metadata=metadata)
    if isinstance(default, dict):  # a fresh dict each time
        return field(default_factory=lambda: dict(default), metadata=metadata)
    return field(default=default, metadata=metadata)


def positive(name: str, value: int | None) -> None:
    """ValueError where a count the command was given is below 1: "--jobs must be at least 1, got 0"."""
    if value is not None and value < 1:
        raise ValueError(f"{name} must be at least 1, got {value}")


_OptionsT = TypeVar("_OptionsT")


@dataclass(frozen=True)
class Command(Generic[_OptionsT]):
    """One ``replicate`` command: its ``name``, its options' dataclass, the function that runs it (the
    typed options → the exit status), the one-line ``help`` of ``replicate --help`` and the
    ``description`` of its own ``--help``."""

    name: str
    options: type[_OptionsT]
    run: Callable[[_OptionsT], int]
    help: str
    description: str
