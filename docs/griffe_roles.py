"""Griffe extension for the docs build: turn the Sphinx roles of jfvbeam's docstrings
(``:func:`~jfvbeam.x.f```, ``:class:`Model```, ...) into mkdocstrings cross-references,
and reST literal-block markers (a line ending in ``::``) into a plain colon.

A role whose target is a jfvbeam object becomes an *optional* autorefs link: it links when
the target is rendered in the API reference and is plain code otherwise, so ``--strict``
never fails on it.  Names without a package prefix are looked up in the enclosing class,
then the module, then the package.  Inside indented code blocks a role becomes its bare
name.
"""

from __future__ import annotations

import html
import re

import griffe

_ROLE = re.compile(r":(?:func|class|meth|mod|data|attr|obj|exc):`([^`]+)`")
_LITERAL = re.compile(r"(\S)::[ \t]*$", re.MULTILINE)


def _lookup(pkg: griffe.Module, path: str):
    """The canonical path of ``path`` (dotted, from the package root) or None."""
    parts = path.split(".")
    if parts[0] != pkg.name:
        return None
    obj = pkg
    try:
        for p in parts[1:]:
            obj = obj.members[p]
        return obj.canonical_path if not obj.is_alias else obj.final_target.path
    except (KeyError, griffe.AliasResolutionError, griffe.CyclicAliasError):
        return None


def _scopes(obj: griffe.Object):
    o = obj
    while o is not None:
        if not o.is_function and not o.is_attribute:
            yield o.path
        o = o.parent


def _resolve(pkg, obj, target):
    if target.startswith(pkg.name + "."):
        return _lookup(pkg, target)
    for scope in _scopes(obj):
        found = _lookup(pkg, f"{scope}.{target}")
        if found:
            return found
    return None


def _rewrite(pkg, obj, text):
    out = []
    for line in text.split("\n"):
        code = line.startswith("    ")

        def repl(match):
            body = match.group(1).strip()
            m = re.fullmatch(r"(.+?)\s*<([^>]+)>", body)  # `title <target>`
            if m:
                title, target = m.group(1), m.group(2)
            else:
                target = body.lstrip("~")
                title = target.rsplit(".", 1)[-1] if body.startswith("~") else target
            if code:
                return title
            found = _resolve(pkg, obj, target.rstrip("()"))
            if not found:
                return f"`{title}`"
            return (f'<autoref identifier="{html.escape(found)}" optional>'
                    f"<code>{html.escape(title)}</code></autoref>")

        out.append(_ROLE.sub(repl, line))
    return _LITERAL.sub(r"\1:", "\n".join(out))


def _walk(obj, seen):
    if obj.path in seen:
        return
    seen.add(obj.path)
    yield obj
    for member in obj.members.values():
        if not member.is_alias:
            yield from _walk(member, seen)


class SphinxRoles(griffe.Extension):
    """Rewrite every docstring once the package is loaded (all targets known)."""

    def on_package(self, *, pkg: griffe.Module, **kwargs) -> None:  # noqa: D102
        for obj in _walk(pkg, set()):
            if obj.docstring is not None:
                obj.docstring.value = _rewrite(pkg, obj, obj.docstring.value)
