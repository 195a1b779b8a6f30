"""Sphinx configuration of the docs site (``replicate report``, :mod:`replication.publish.site`).

The site is built from a staging folder that :func:`replication.publish.site.stage_site` assembles:
these pages, the executed notebooks (rendered as stored: nothing is executed), the figures. Nothing
loads from the network: MathJax is served from the site (sphinx-mathjax-offline), the theme bundles
its assets, and search is Sphinx's own index.
"""

import re

from docutils import nodes

project = "ATRTD3 replication"
author = "The ATRTD3 replication authors"
copyright = f"2026, {author} (MIT licence)"
extensions = [
    "myst_nb",
    "sphinx.ext.autodoc",
    "sphinx-mathjax-offline",
]
nb_execution_mode = "off"  # the notebooks are stored executed (replicate regenerate); the site renders them
nb_merge_streams = True
myst_enable_extensions = ["dollarmath", "amsmath"]
myst_heading_anchors = 3
html_theme = "furo"
html_title = "ATRTD3 replication"
# search summaries fetch() each page, which a browser refuses over file:// (the site works offline)
html_show_search_summary = False
html_static_path = ["_static"]
html_css_files = ["site.css"]
# no module index page: the API page lists the modules, and the index loads an image furo does not ship
html_domain_indices = False
exclude_patterns = ["_build", "**.ipynb_checkpoints"]
autodoc_member_order = "bysource"
autodoc_typehints = "description"
suppress_warnings = ["myst.header", "misc.highlighting_failure"]
# Every cross-reference must resolve (with -W, an unresolved one fails the build), but for those into
# libraries whose inventories an offline build cannot fetch (no intersphinx): the standard library's,
# numpy's, pandas', torch's and the rest, named here by their roots.
nitpicky = True
_EXTERNAL = (
    "builtins", "argparse", "dataclasses", "collections", "typing", "pathlib", "Path", "types", "concurrent",
    "multiprocessing", "threading",
    "numpy", "np", "pandas", "pd", "torch", "scipy", "matplotlib", "plt", "sympy", "optuna", "gymnasium", "yaml",
    "ArrayLike", "NDArray", "Generator", "sp", "Axes", "VectorEnv", "AutoresetMode", "ObsType", "DataclassInstance",
    "action_space", "np_random_seed",  # gymnasium's, in the docstrings our environments inherit
)  # fmt: skip
nitpick_ignore_regex = [
    (r"py:.*", rf"({'|'.join(_EXTERNAL)})(\..*)?"),
    (r"py:.*", r"(.*\.)?_[A-Za-z]\w*"),  # a private name in a signature: not part of the API, not documented
]


def _escape_bars(app, what, name, obj, options, lines):
    """The docstrings write |x| for an absolute value or a norm, which reStructuredText reads as a
    substitution: escape the bars (the docstrings use no reStructuredText tables)."""
    lines[:] = [line.replace("|", "\\|") for line in lines]


_BREAK_AFTER = re.compile(r"(?<=[_.=])(?=[^\s_.=])")
"""Where an identifier in a table cell may wrap: after an underscore, a dot or an equals sign
(``late_success_median``, ``agent.actor_lr``, ``env.target_mode=per_episode``). The site's CSS
wraps cells at word boundaries only, so that a narrow column never breaks a word."""


def _break_identifiers(app, doctree, docname):
    """Give every identifier in a table cell a line-break opportunity (``<wbr>``) after each
    :data:`_BREAK_AFTER` mark, as a browser gives a URL; words stay whole."""
    for entry in doctree.findall(nodes.entry):
        for text in list(entry.findall(nodes.Text)):
            pieces = _BREAK_AFTER.split(str(text))
            if len(pieces) == 1:
                continue
            parts: list[nodes.Node] = []
            for piece in pieces:
                parts += [nodes.Text(piece), nodes.raw("", "<wbr>", format="html")]
            text.parent.replace(text, parts[:-1])


def setup(app):
    app.connect("autodoc-process-docstring", _escape_bars)
    app.connect("doctree-resolved", _break_identifiers)
