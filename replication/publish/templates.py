"""Sentences in templates: the Jinja2 environment that turns a typed result (a frozen dataclass of
numbers, computed elsewhere in the publish layer) into a results block of the README or a docs page.

A template lives in ``replication/publish/templates/NAME.md.j2`` and reads like the page it fills;
its numbers pass through the filters below, so that a value is written the same way everywhere. An
undefined name is an error, never an empty string."""

from __future__ import annotations

from functools import cache
from typing import Any

__all__ = ["endpoint_value", "number", "render", "signed", "signed_number"]


def number(value: float, digits: int = 0, sign: bool = False) -> str:
    """``value`` at ``digits`` decimals with thousands separated ("1,504", "+0.05"); "+" before a
    positive value where ``sign``. A negative value keeps its minus sign (ASCII "-", as the tables); one
    that rounds to zero loses it ("0", "+0")."""
    return f"{value:{'+' if sign else ''}z,.{digits}f}"


def signed_number(value: float, digits: int = 0) -> str:
    """:func:`number` with its sign."""
    return number(value, digits, sign=True)


def signed(value: float) -> str:
    """A difference of shares with its sign at two decimals, or at one significant digit where two
    decimals would round it to zero (an interval's end at +0.005 is not at 0)."""
    return f"{value:+.2f}" if round(value, 2) != 0 or value == 0 else f"{value:+.1g}"


def endpoint_value(value: float, endpoint: str, sign: str = "") -> str:
    """A value of ``endpoint`` as the answers and tables show it: a count of episodes at no decimal, a
    share (or a rate) at two (:func:`signed` with ``sign`` "+")."""
    if endpoint.startswith("restricted_episodes_to_"):
        return f"{value:{sign}.0f}"
    return signed(value) if sign else f"{value:.2f}"


def _minus(value: float, digits: int = 1) -> str:
    """``value`` at ``digits`` decimals with a typographic minus: -3.25 → "−3.2" (the claims' tables)."""
    return f"{value:.{digits}f}".replace("-", "−")


def _missing(value: Any) -> bool:
    """Jinja test ``is missing``: None or NaN (an empty cell of an exported table)."""
    return value is None or value != value


def _p(value: float) -> str:
    """A p-value at two significant digits: "0.031", "1.6e-06"."""
    return f"{value:.2g}"


def _g(value: float, digits: int = 6, sign: bool = False) -> str:
    """``value`` at ``digits`` significant digits, as Python's ``g`` format writes it: "+0.0547", "1.6e-06"."""
    return f"{value:{'+' if sign else ''}.{digits}g}"


def _percent(value: float, digits: int = 0) -> str:
    """A share as a percentage: 0.159 → "15.9%" at one digit."""
    return f"{100 * value:.{digits}f}%"


def _points(value: float, sign: bool = False) -> str:
    """A difference of shares in percentage points, whole: 0.0547 → "5", with ``sign`` "+5"."""
    return number(100 * value, 0, sign)


@cache
def _environment() -> Any:
    import jinja2

    env = jinja2.Environment(
        loader=jinja2.PackageLoader("replication.publish", "templates"),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        autoescape=False,  # Markdown, not HTML
    )
    from replication.analysis.confirmatory import endpoint_label

    env.filters.update(number=number, signed=signed_number, g=_g, p=_p, percent=_percent, points=_points)
    env.filters.update(difference=signed, value=endpoint_value, minus=_minus, endpoint_label=endpoint_label)
    env.tests["missing"] = _missing
    return env


def render(name: str, **context: Any) -> str:
    """The template ``NAME.md.j2`` filled with ``context``; lines joined by the template's own
    breaks, trailing spaces removed, ending in one newline."""
    text = _environment().get_template(f"{name}.md.j2").render(**context)
    return "\n".join(line.rstrip() for line in text.strip().splitlines()) + "\n"
