"""mkdocs hook: the API page must document every name in ``nanorotor.__all__``.

Each ``::: identifier`` line of docs/api.md is resolved by import; a public name of
``nanorotor`` that none of them resolves to (the same object) fails the build, so that a name
added to ``__all__`` cannot be left out of the reference.
"""

from __future__ import annotations

import re
from importlib import import_module

from mkdocs.exceptions import PluginError

_DIRECTIVE = re.compile(r"^:::\s+(\S+)", re.MULTILINE)


def _resolve(identifier: str) -> object:
    parts = identifier.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj = import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        for attr in parts[cut:]:
            obj = getattr(obj, attr)
        return obj
    raise PluginError(f"api.md: cannot import {identifier!r}")


def on_page_markdown(markdown: str, page, config, files) -> str:
    if page.file.src_uri != "api.md":
        return markdown
    import nanorotor

    documented = [_resolve(ident) for ident in _DIRECTIVE.findall(markdown)]
    missing = [
        name
        for name in nanorotor.__all__
        if not any(obj is getattr(nanorotor, name) for obj in documented)
    ]
    if missing:
        raise PluginError(f"docs/api.md does not document nanorotor.{', nanorotor.'.join(missing)}")
    return markdown
