"""Griffe extension for the API page: Sphinx cross-reference roles in docstrings as code.

The docstrings use reStructuredText roles (``:class:`~nanorotor.config.Config```,
``:func:`simulate```); Markdown would show them literally. Each becomes inline code of the
name as Sphinx displays it (``~`` keeps the last component).
"""

from __future__ import annotations

import re
from typing import Any

import griffe

_ROLE = re.compile(r":(?:py:)?(?:class|func|meth|mod|attr|data|exc|obj|const):`(~?)([^`]+)`")


def _code(match: re.Match) -> str:
    short, target = match.groups()
    return f"`{target.rsplit('.', 1)[-1] if short else target}`"


class SphinxRoles(griffe.Extension):
    def on_instance(self, *, obj: griffe.Object, **kwargs: Any) -> None:
        if obj.docstring is not None:
            obj.docstring.value = _ROLE.sub(_code, obj.docstring.value)
