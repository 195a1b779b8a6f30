"""Readable views of the frozen configuration dataclasses: each field's value, its docstring, and
whether the value is the paper's or our interpretation (the docstring says which)."""

from __future__ import annotations

import ast
import dataclasses
import inspect
import itertools
import textwrap
from functools import cache
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import pandas as pd
    from _typeshed import DataclassInstance

__all__ = ["config_frame", "field_docs"]


@cache
def field_docs(cls: type) -> dict[str, str]:
    """The docstring under each field of dataclass ``cls`` (the string literal after its annotation)."""
    tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
    class_def = tree.body[0]
    assert isinstance(class_def, ast.ClassDef), f"{cls!r} is not a class"
    body = class_def.body
    docs = {}
    for node, following in itertools.pairwise(body):
        if (
            isinstance(node, ast.AnnAssign)
            and isinstance(node.target, ast.Name)
            and isinstance(following, ast.Expr)
            and isinstance(following.value, ast.Constant)
            and isinstance(following.value.value, str)
        ):
            docs[node.target.id] = " ".join(following.value.value.split())
    return docs


def _source(doc: str) -> str:
    if "Interpretation" in doc:
        return "interpretation"
    return "paper" if "Paper" in doc else "implementation"


def config_frame(config: DataclassInstance) -> pd.DataFrame:
    """A pandas DataFrame of ``config``'s fields: value, source (paper / interpretation), description."""
    import pandas as pd

    docs = field_docs(type(config))
    rows = [
        {
            "field": f.name,
            "value": repr(getattr(config, f.name)),
            "source": _source(docs.get(f.name, "")),
            "description": docs.get(f.name, ""),
        }
        for f in dataclasses.fields(config)
    ]
    return pd.DataFrame(rows).set_index("field")
